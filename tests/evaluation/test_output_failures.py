"""A picture that cannot be drawn costs that picture, never an episode or the run.

On the fake room with the stand-in agent: the agent's map is corrupt (its occupancy grid holds
strings), so the episode map and the video's frames fail inside the workers; every record must still
be in ``episodes.jsonl``, the run must finish, and the failures must be named in ``summary.json``,
``report.md`` and ``output_failures.jsonl``.
"""

from __future__ import annotations

import json
from pathlib import Path

import evalfakes as F

from metanav.commands.view import prepare_page
from metanav.config import load_config
from metanav.evaluation.run import optional_outputs, rundir
from metanav.evaluation.run.harness import run_evaluation
from metanav.evaluation.run.optional_outputs import OutputFailure, OutputGuard

VOLATILE = ("wall_s", "model_ms")


def _config(*extra: str):
    return load_config("fast", "metanav", ["eval.progress=false", "eval.bootstrap_samples=100", *extra])


def _stable(out: Path) -> list[dict]:
    lines = [json.loads(line) for line in (out / rundir.EPISODES_FILE).read_text().splitlines()]
    rows = [{k: v for k, v in r.items() if k not in VOLATILE} for r in lines]
    return sorted(rows, key=lambda r: (r["episode_index"], r["subtask_index"]))


def test_a_drawer_failing_inside_workers_loses_no_record(tmp_path):
    episodes = F.make_goat_episodes(4)
    settings = ("eval.workers=2", "eval.pictures=4", "eval.videos=2", "eval.plots=true")
    broken = tmp_path / "broken"
    summary = run_evaluation(_config(*settings), broken, episodes=episodes, factory=F.FakeFactory(corrupt_map=True))
    clean = tmp_path / "clean"
    run_evaluation(_config(*settings), clean, episodes=episodes, factory=F.FakeFactory())

    assert _stable(broken) == _stable(clean)  # every record, as a clean run writes it
    assert summary["episodes"] == 4
    failures = json.loads((broken / rundir.SUMMARY_FILE).read_text())["output_failures"]
    maps = [f for f in failures if f["output"] == "episode map"]
    assert sorted(f["episode_index"] for f in maps) == [0, 1, 2, 3]
    assert all("TypeError" in f["error"] and "topdown.py" in f["error"] for f in maps)
    frames = [f for f in failures if f["output"].startswith("episode video")]
    assert sorted(f["episode_index"] for f in frames) == [0, 1]  # the two episodes with a video, once each
    assert not list((broken / rundir.PICTURES_DIR).glob("*_map.png"))
    assert (broken / rundir.PICTURES_DIR / "calls_per_episode.png").is_file()  # the run's own plots still drawn
    report = (broken / rundir.REPORT_FILE).read_text()
    assert "Warnings: outputs not written" in report and "episode 3 (fake/room|3): episode map was not written" in report
    assert (broken / "report.html").is_file()
    kept = [f for f in failures if f["output"].startswith("episode map inputs")]
    assert len(kept) == 4 and all("Python objects" in f["error"] for f in kept)  # a corrupt map cannot be kept either
    logged = optional_outputs.read_failures(broken)
    assert len(logged) == len(failures)  # the per-episode log holds them for a resume or a grown run
    assert json.loads((clean / rundir.SUMMARY_FILE).read_text())["output_failures"] == []
    assert "Warnings" not in (clean / rundir.REPORT_FILE).read_text()


def test_records_are_on_disk_before_any_picture_is_drawn(tmp_path, monkeypatch):
    from metanav.viz import topdown

    out = tmp_path / "run"
    seen: list[int] = []

    def draw_and_fail(path, episode, records, snapshot, floor_plan=None):
        log = (out / rundir.EPISODES_FILE).read_text().splitlines()
        seen.append(sum(json.loads(line)["episode_id"] == episode.episode_id for line in log))
        raise RuntimeError("drawer broke")

    monkeypatch.setattr(topdown, "draw_episode_map", draw_and_fail)
    run_evaluation(_config("eval.pictures=3", "eval.videos=0"), out, episodes=F.make_goat_episodes(3),
                   factory=F.FakeFactory())
    assert seen == [2, 2, 2]  # both subtask lines of the episode were in the log when its map was drawn
    failures = json.loads((out / rundir.SUMMARY_FILE).read_text())["output_failures"]
    assert [f["error"].split(" (at ")[0] for f in failures] == ["RuntimeError: drawer broke"] * 3

    # the inputs of each map were kept; view --rebuild draws the maps from them with the drawer mended
    monkeypatch.undo()
    pictures = out / rundir.PICTURES_DIR
    assert len(list(pictures.glob("*_map_inputs.npz"))) == 3 and not list(pictures.glob("*_map.png"))
    (pictures / "0002_room_2_map_inputs.npz").write_bytes(b"not an npz")  # one of them corrupt
    prepare_page(out, rebuild=True)
    assert sorted(p.name for p in pictures.glob("*_map.png")) == ["0000_room_0_map.png", "0001_room_1_map.png"]
    assert [p.name for p in pictures.glob("*_map_inputs.npz")] == ["0002_room_2_map_inputs.npz"]  # kept: not drawn
    page = (out / "report.html").read_text()
    assert page.count("drawn since by metanav view --rebuild") == 2 and page.count("not written: episode 2") == 1


def test_failures_of_an_earlier_part_of_a_run_survive_a_resume(tmp_path):
    out = tmp_path / "run"
    factory = F.FakeFactory(corrupt_map=True)
    run_evaluation(_config("eval.pictures=-1", "eval.videos=0", "eval.episodes=2"), out,
                   episodes=F.make_goat_episodes(2), factory=factory)
    summary = run_evaluation(_config("eval.pictures=-1", "eval.videos=0", "eval.episodes=3"), out,
                             episodes=F.make_goat_episodes(3), factory=factory)
    maps = [f["episode_index"] for f in summary["output_failures"] if f["output"] == "episode map"]
    assert sorted(maps) == [0, 1, 2]


def test_the_guard_records_one_line_and_lets_interrupts_through(capsys):
    guard = OutputGuard(7, "scene|7")
    assert guard.attempt("episode map", lambda: 1 / 0) is None
    assert guard.attempt("goal images", lambda: "drawn") == "drawn"
    (failure,) = guard.failures
    assert failure.output == "episode map" and failure.episode_index == 7
    assert failure.error.startswith("ZeroDivisionError: division by zero (at test_output_failures.py:")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "episode 7 (scene|7): episode map was not written" in err

    def interrupted():
        raise KeyboardInterrupt

    try:
        guard.attempt("episode video", interrupted)
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("Ctrl-C inside a drawer must stop the run")


def test_a_hostile_error_message_stays_one_short_line():
    def hostile():
        raise ValueError("x\n" * 5000)

    guard = OutputGuard()
    guard.attempt("run page (report.html)", hostile)
    line = guard.failures[0].describe()
    assert "\n" not in line and len(line) < 400


def test_a_torn_or_foreign_failure_log_is_read_around(tmp_path):
    good = OutputFailure("episode map", "TypeError: bad", 1, "s|1")
    optional_outputs.append_failures(tmp_path, [good])
    with open(tmp_path / optional_outputs.OUTPUT_FAILURES_FILE, "a", encoding="utf-8") as fh:
        fh.write('[1, 2]\n{"no_output": 1}\n{"output": "episode vid')
    assert optional_outputs.read_failures(tmp_path) == [good]


def test_compare_writes_its_tables_when_its_page_and_plots_fail(tmp_path, monkeypatch, capsys):
    from metanav import viz
    from metanav.cli import main

    flags = ("eval.pictures=0", "eval.videos=0", "eval.plots=false")
    episodes = F.make_goat_episodes(2)
    for name, factory in (("a", F.FakeFactory()), ("b", F.FakeFactory(give_up_after=2))):
        run_evaluation(_config(*flags), tmp_path / name, episodes=episodes, factory=factory, label=name)

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(viz.html, "write_comparison_page", broken)
    monkeypatch.setattr(viz.plots, "plot_calls", broken)
    rc = main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "cmp")])
    assert rc == 0
    text = (tmp_path / "cmp" / "compare.md").read_text()
    assert "Not written:** comparison page (report.html) was not written: OSError: disk full" in text
    assert "plot of calls per episode was not written" in text and (tmp_path / "cmp" / "compare.json").is_file()
    assert "warning: comparison page" in capsys.readouterr().err
