"""The run folder, resume after a crash (SIGKILL), workers (pool, Ray) and bad input, on the fake
room with the stand-in agent (fast, exact)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import evalfakes as F
import pytest

from metanav.config import ConfigError, load_config
from metanav.evaluation.run import harness, rundir
from metanav.evaluation.run.harness import pool_order, run_evaluation

FAKES_DIR = str(Path(F.__file__).parent)
VOLATILE = ("wall_s", "model_ms")


def _config(*extra: str):
    return load_config("fast", "metanav", ["eval.progress=false", "eval.videos=0", "eval.pictures=0",
                                           "eval.plots=false", "eval.bootstrap_samples=100", *extra])


def _lines(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / rundir.EPISODES_FILE).read_text().splitlines()]


def _stable(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in records]


class ExplodingFactory(F.FakeFactory):
    def make_env(self, config):
        raise AssertionError("an episode was started although the run should have been refused")


def test_run_writes_folder_and_summary(tmp_path):
    out = tmp_path / "run"
    s = run_evaluation(_config("eval.plots=true", "eval.pictures=1", "eval.videos=1"), out,
                       episodes=F.make_goat_episodes(3), factory=F.FakeFactory(detour=(9, 1)))
    for name in ("config.yaml", "episodes.jsonl", "summary.json", "report.md", "pictures/calls_per_episode.png",
                 "pictures/sr_spl_by_goal_type.png", "pictures/0000_room_0_map.png", "pictures/0000_room_0.gif"):
        assert (out / name).is_file(), name
    assert not (out / "pictures" / "0001_room_1_map.png").exists()  # eval.pictures=1: the first episode only
    assert len(_lines(out)) == 6
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["episodes"] == 3 and on_disk["subtasks"] == 6 and on_disk["benchmark"] == "goat"
    assert 0.0 <= s["success_rate"] <= 1.0 and 0.0 <= s["spl"] <= 1.0
    assert "| SR (%) |" in (out / "report.md").read_text()


def test_rerun_same_folder_runs_nothing_more(tmp_path):
    out = tmp_path / "run"
    eps = F.make_goat_episodes(3)
    first = run_evaluation(_config(), out, episodes=eps, factory=F.FakeFactory())
    before = (out / rundir.EPISODES_FILE).read_text()
    second = run_evaluation(_config(), out, episodes=eps, factory=ExplodingFactory())
    assert (out / rundir.EPISODES_FILE).read_text() == before
    assert second["success_rate"] == first["success_rate"] and second["subtasks"] == first["subtasks"]


def test_torn_tail_is_redone_whole_and_never_double_counted(tmp_path):
    out = tmp_path / "run"
    eps = F.make_goat_episodes(4)
    run_evaluation(_config(), out, episodes=eps[:2], factory=F.FakeFactory())
    full = _stable(_lines(out))
    # simulate a crash: a finished episode, then only subtask 0 of episode 2 and a cut-off line
    log = out / rundir.EPISODES_FILE
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:2]) + lines[2] + lines[3][:40])
    finished = rundir.load_finished(log)
    assert list(finished) == [F.make_goat_episodes(1)[0].scene_id + "|0"]
    assert log.read_text() == "".join(lines[:2])  # repaired to whole episodes
    run_evaluation(_config(), out, episodes=eps[:2], factory=F.FakeFactory())
    assert _stable(_lines(out)) == full


def test_folder_of_another_config_is_refused_before_any_episode(tmp_path):
    out = tmp_path / "run"
    run_evaluation(_config(), out, episodes=F.make_goat_episodes(1), factory=F.FakeFactory())
    with pytest.raises(ConfigError, match=r"planner\.alpha"):
        run_evaluation(_config("planner.alpha=0.25"), out, episodes=F.make_goat_episodes(1), factory=ExplodingFactory())
    # runtime-only settings may differ on resume
    run_evaluation(_config("eval.workers=2"), out, episodes=F.make_goat_episodes(1), factory=ExplodingFactory())


def test_bad_settings_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="unknown benchmark 'nope'"):
        run_evaluation(_config("eval.benchmark=nope"), tmp_path / "a", episodes=F.make_goat_episodes(1), factory=ExplodingFactory())
    with pytest.raises(ConfigError, match="executor"):
        run_evaluation(_config("eval.executor=slurm"), tmp_path / "b", episodes=F.make_goat_episodes(1), factory=ExplodingFactory())
    with pytest.raises(ConfigError, match="does not exist"):
        run_evaluation(_config(f"eval.data={tmp_path / 'missing.json.gz'}"), tmp_path / "c", factory=ExplodingFactory())
    assert not (tmp_path / "a").exists()


KILL_SCRIPT = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {fakes!r})
    import evalfakes as F
    from metanav.config import load_config
    from metanav.evaluation.run.harness import run_evaluation
    cfg = load_config("fast", "metanav", ["eval.progress=false", "eval.videos=0", "eval.pictures=0"])
    run_evaluation(cfg, {out!r}, episodes=F.make_goat_episodes(8), factory=F.FakeFactory(sleep_s=0.03))
    """
)


def test_resume_after_sigkill_mid_run(tmp_path):
    out = tmp_path / "run"
    script = tmp_path / "run_eval.py"
    script.write_text(KILL_SCRIPT.format(fakes=FAKES_DIR, out=str(out)))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    log = out / rundir.EPISODES_FILE
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.is_file() or len(log.read_text().splitlines()) < 4):
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    survived = log.read_text()
    n_before = len(survived.splitlines())
    assert 4 <= n_before < 16, "kill should land mid-run"
    run_evaluation(_config(), out, episodes=F.make_goat_episodes(8), factory=F.FakeFactory())
    final = log.read_text()
    complete_prefix = "".join(line + "\n" for line in survived.splitlines()[: n_before - n_before % 2])
    assert final.startswith(complete_prefix)  # finished episodes kept verbatim
    keys = [(r["episode_key"], r["subtask_index"]) for r in _lines(out)]
    assert len(keys) == len(set(keys)) == 16  # 8 episodes × 2 subtasks, none twice
    s = json.loads((out / "summary.json").read_text())
    assert s["episodes"] == 8 and s["subtasks"] == 16
    reference = tmp_path / "ref"
    run_evaluation(_config(), reference, episodes=F.make_goat_episodes(8), factory=F.FakeFactory())
    by_key = lambda rs: sorted(_stable(rs), key=lambda r: (r["episode_index"], r["subtask_index"]))
    assert by_key(_lines(out)) == by_key(_lines(reference))


def test_two_pool_workers_match_one(tmp_path):
    eps = F.make_goat_episodes(4)
    one = run_evaluation(_config(), tmp_path / "one", episodes=eps, factory=F.FakeFactory(detour=(5, 5)))
    two = run_evaluation(_config("eval.workers=2"), tmp_path / "two", episodes=eps, factory=F.FakeFactory(detour=(5, 5)))
    order = lambda rs: sorted(_stable(rs), key=lambda r: (r["episode_index"], r["subtask_index"]))
    assert order(_lines(tmp_path / "one")) == order(_lines(tmp_path / "two"))
    assert one["success_rate"] == two["success_rate"] and one["spl"] == two["spl"]


def test_pools_are_handed_the_last_episodes_longest_first(monkeypatch):
    """A 3-subtask episode handed out last would run alone at the end while the other worker idles;
    before the tail, index order keeps a house's episodes together."""
    monkeypatch.setattr(harness, "TAIL_PER_WORKER", 3)
    sizes = (3, 1, 1, 3, 2, 3, 1)  # subtasks of episodes 0-6
    eps = list(enumerate(F.goat_episode(i, [(2.0, 2.0)] * n) for i, n in enumerate(sizes)))
    assert [i for i, _ in pool_order(eps, workers=2)] == [0, 3, 5, 4, 1, 2, 6]  # the last 6 sorted
    assert [i for i, _ in pool_order(eps, workers=1)] == [0, 1, 2, 3, 5, 4, 6]  # the last 3 sorted
    assert [i for i, _ in pool_order(eps[:2], workers=2)] == [0, 1]


def test_ray_executor_matches_one_worker(tmp_path):
    pytest.importorskip("ray")
    eps = F.make_goat_episodes(3)
    run_evaluation(_config(), tmp_path / "one", episodes=eps, factory=F.FakeFactory(detour=(2, 8)))
    run_evaluation(_config("eval.executor=ray", "eval.workers=2"), tmp_path / "ray", episodes=eps, factory=F.FakeFactory(detour=(2, 8)))
    order = lambda rs: sorted(_stable(rs), key=lambda r: (r["episode_index"], r["subtask_index"]))
    assert order(_lines(tmp_path / "one")) == order(_lines(tmp_path / "ray"))


def test_records_carry_the_code_version_and_mixed_versions_are_flagged(tmp_path):
    from metanav.evaluation.records import SubtaskRecord
    from metanav.evaluation.run.version import code_fingerprint
    from metanav.evaluation.scoring.report import render_report
    from metanav.evaluation.scoring.summary import summarize

    out = tmp_path / "run"
    s = run_evaluation(_config(), out, episodes=F.make_goat_episodes(2), factory=F.FakeFactory())
    assert s["code_versions"] == [code_fingerprint()]
    assert "Warning" not in (out / "report.md").read_text()
    recs = [SubtaskRecord.from_dict(d) for d in _lines(out)]
    recs[-1].code_version = "000000000000"  # as if the code changed before the last episode
    mixed = summarize(recs, _config(), "x")
    assert len(mixed["code_versions"]) == 2
    assert "different code versions" in render_report(mixed)


def test_episodes_made_by_other_code_are_flagged(tmp_path):
    out = tmp_path / "run"
    s = run_evaluation(_config(), out, episodes=F.make_goat_episodes(1), factory=F.FakeFactory(),
                       episodes_version="0123456789ab")
    assert s["episodes_code_version"] == "0123456789ab"
    assert "episodes were made by code version `0123456789ab`" in (out / "report.md").read_text()
