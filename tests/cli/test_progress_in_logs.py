"""Progress written to a log file is plain lines at a bounded rate (no tqdm
carriage returns), and ``--quiet`` turns every kind of progress off."""

from __future__ import annotations

import io

import evalfakes as F

from metanav.cli import main
from metanav.config import load_config
from metanav.evaluation.run import harness
from metanav.evaluation.run.harness import run_evaluation
from metanav.evaluation.run.progress import Progress


def test_progress_off_a_terminal_is_bounded_plain_lines(capsys, tmp_path):
    log = io.StringIO()
    progress = Progress(50, [], stream=log)
    for _ in range(50):
        progress.update([])
    progress.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and 1 <= len(lines) <= 11
    assert lines[-1].startswith("episodes 50/50")
    flags = ["eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20", "eval.episodes=2"]
    run_evaluation(load_config("fast", "metanav", flags), tmp_path / "r", episodes=F.make_goat_episodes(2),
                   factory=F.FakeFactory())
    err = capsys.readouterr().err
    assert "\r" not in err and "episodes 2/2, SR=100.0%" in err


def test_quiet_turns_progress_off(capsys, tmp_path, monkeypatch):
    for command in ("eval", "ablate", "sweep"):
        extra = ["--param", "replan_interval", "--values", "1,2"] if command == "sweep" else []
        rc = main([command, "--quiet", "--print-config", "--out", str(tmp_path / command), *extra])
        out = capsys.readouterr().out
        assert rc == 0 and "progress: true" not in out and "progress: false" in out, command
        assert not (tmp_path / command).exists()
    episodes = F.make_goat_episodes(1)
    monkeypatch.setattr(harness, "load_episodes", lambda config: episodes)  # the command line on the fake world
    monkeypatch.setattr(harness, "DefaultFactory", F.FakeFactory)
    rc = main(["ablate", "--variants", "metanav,no-reflection", "--episodes", "1", "--quiet", "--out", str(tmp_path / "a"),
               "eval.pictures=0", "eval.videos=0", "eval.plots=false"])
    err = capsys.readouterr().err
    assert rc == 0 and "configuration 1 of 2" not in err and "episodes 1/1" not in err
