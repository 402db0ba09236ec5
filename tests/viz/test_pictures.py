"""Pictures are written and not blank: the top-down episode map, the episode GIF and the report plots."""

from __future__ import annotations

import evalfakes as F
import numpy as np
from PIL import Image

from metanav.config import load_config
from metanav.evaluation.run.runner import goal_points, run_episode
from metanav.evaluation.scoring.summary import summarize
from metanav.viz.plots import plot_calls, plot_configurations, plot_goal_types, plot_sensitivity
from metanav.viz.topdown import draw_episode_map, episode_stem
from metanav.viz.video import BANNER, LEGEND, PANEL, EpisodeRecorder, video_limit, video_wanted


def _not_blank(path, min_std=10.0) -> np.ndarray:
    img = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)
    assert img.shape[0] > 50 and img.shape[1] > 50
    assert img.std() > min_std, f"{path} looks blank (pixel std {img.std():.1f})"
    return img


def _episode():
    config = load_config("fast", "metanav", ["eval.bootstrap_samples=50"])
    episode = F.goat_episode(3, [(4.0, 5.0), (8.0, 2.0)])
    env, agent = F.FakeEnv(), F.StandInAgent(detour=(2.0, 8.0))
    rec = EpisodeRecorder([goal_points(s) for s in episode.subtasks])
    records = run_episode(env, agent, episode, config, observer=rec)
    return config, episode, env, agent, rec, records


def test_topdown_map_draws_trajectory_goal_reflection(tmp_path):
    _, episode, env, agent, _, records = _episode()
    assert records[0].reflection_points, "the stand-in reflects at step 2"
    path = draw_episode_map(tmp_path / f"{episode_stem(3, episode)}_map.png", episode, records, agent.snapshot(),
                            floor_plan=env.floor_plan())
    img = _not_blank(path)
    # the goal star is red: some strongly red pixels exist
    red = (img[..., 0] > 180) & (img[..., 1] < 80) & (img[..., 2] < 80)
    assert red.sum() > 20
    # without a floor plan (agent-side data only) it still draws
    _not_blank(draw_episode_map(tmp_path / "agent_only.png", episode, records, agent.snapshot()))


def test_episode_gif_has_changing_frames(tmp_path):
    *_, env, _, rec, records = _episode()
    path = rec.write(tmp_path / "ep.gif", floor_plan=env.floor_plan(), instructions=[r.instruction for r in records])
    gif = Image.open(path)
    assert gif.n_frames == sum(r.steps + 1 for r in records)  # one frame per decision
    frames = []
    for k in (0, gif.n_frames - 1):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), dtype=np.float64))
    assert frames[0].shape[:2] == (PANEL + BANNER + LEGEND, 2 * PANEL)  # view beside the map, text above and below
    assert all(f.std() > 10 for f in frames)
    assert np.abs(frames[0] - frames[1]).mean() > 1.0  # the map and the view change over the episode


def test_report_plots(tmp_path):
    config, *_, records = _episode()
    s = summarize(records, config, "stand-in")
    s2 = dict(s, agent="other")
    _not_blank(plot_goal_types(s, tmp_path / "types.png"))
    _not_blank(plot_calls({"a": s, "b": s2}, tmp_path / "calls.png"))
    _not_blank(plot_configurations({"a": s, "b": s2}, tmp_path / "cfg.png"))
    _not_blank(plot_sensitivity("replan_interval", [1, 2], [s, s2], tmp_path / "sens.png"))


def test_episode_frames_one_jpeg_per_decision(tmp_path):
    *_, env, _, rec, records = _episode()
    written = rec.write_frames(tmp_path / "frames", floor_plan=env.floor_plan())
    assert len(written) == sum(r.steps + int(r.stopped) for r in records)  # one per act() call
    assert (tmp_path / "frames" / "s1_000.jpg").is_file()  # subtask 2's first decision
    _not_blank(written[-1])


def test_videos_setting_takes_a_count_or_all():
    assert video_wanted("all", 10**6) and video_wanted(-1, 5) and video_wanted("3", 2)
    assert not video_wanted("3", 3) and not video_wanted(0, 0)
    for bad in ("some", "-2", "1.5"):
        try:
            video_limit(bad)
        except ValueError as exc:
            assert "eval.videos" in str(exc) and repr(bad) in str(exc)
        else:
            raise AssertionError(f"{bad!r} accepted")
