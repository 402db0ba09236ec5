"""Nothing lost, nothing overwritten; errors a person can read.

Every refusal is checked the same way: the command exits non-zero with one line on stderr that names
the folder, and every file in the folder has the md5 it had before.
"""

from __future__ import annotations

import errno
import os

import evalfakes as F
import pytest
from cli_runner import run_cli
from runfolder_helpers import QUIET, finished_run, md5s, one_line_error, use_fake_stack

from metanav.cli import main
from metanav.commands.demo import demo_config
from metanav.config import load_config
from metanav.evaluation.run import harness, rundir
from metanav.evaluation.run.experiments import ABLATION_VARIANTS, run_many, write_combined
from metanav.evaluation.run.harness import run_evaluation


@pytest.fixture
def fake_stack(monkeypatch: pytest.MonkeyPatch) -> list:
    """The command line runs the fake world: three fake episodes and the stand-in agent."""
    return use_fake_stack(monkeypatch)


# ----------------------------------------------------------------------------------------------
# 4. Nothing lost, nothing overwritten
# ----------------------------------------------------------------------------------------------


def test_bad_override_writes_nothing(capsys, tmp_path):
    out = tmp_path / "x"
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "sensor.width=-5")
    assert rc == 2 and "sensor image size must be positive" in one_line_error(err)
    assert not out.exists()


def test_folder_without_a_finished_episode_counts_as_fresh(capsys, tmp_path, fake_stack):
    out = tmp_path / "x"
    out.mkdir()
    # what a start that failed after the folder was written leaves: another config, an empty log
    (out / "config.yaml").write_text(rundir.to_yaml(load_config("fast", "metanav", ["sensor.width=33"])))
    (out / "episodes.jsonl").write_text('{"episode_key": "torn')
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 0, err
    assert len(rundir.read_finished(out / "episodes.jsonl")[0]) == 2
    assert "width: 320" in (out / "config.yaml").read_text()


def test_finished_run_of_another_config_is_untouched(capsys, tmp_path, fake_stack):
    out = tmp_path / "run"
    finished_run(out)
    before = md5s(out)
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "--episodes", "2", *QUIET, "planner.alpha=0.7")
    line = one_line_error(err)
    assert rc == 2 and "different config" in line and "planner.alpha" in line and str(out) in line
    assert md5s(out) == before


def test_eval_into_an_ablate_folder_is_refused(capsys, tmp_path, fake_stack):
    out = tmp_path / "ablate"
    items = [(v, load_config("fast", v, [*QUIET, "eval.episodes=2"]), out / v) for v in ("metanav", "no-reflection")]
    summaries = run_many(items, factory=F.FakeFactory())
    labels = [ABLATION_VARIANTS[v] for v in ("metanav", "no-reflection")]
    write_combined(out, "Ablation", list(zip(labels, summaries)), "variant", kind="ablate")
    capsys.readouterr()
    before = md5s(out)
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 2 and "combined ablate/sweep report" in one_line_error(err)
    rc, _, err = run_cli(capsys, "sweep", "--param", "alpha", "--values", "0.5,1", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 2 and "`ablate`, not `sweep:planner.alpha`" in one_line_error(err)
    rc, _, err = run_cli(capsys, "ablate", "--variants", "metanav", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 2 and ABLATION_VARIANTS["no-reflection"] in one_line_error(err)  # would drop a row of its report
    assert md5s(out) == before
    # the same ablation again resumes (nothing to run) and may rewrite its own report
    rc, _, err = run_cli(capsys, "ablate", "--variants", "metanav,no-reflection", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 0, err
    assert "configuration 1 of 2: metanav" in err and "1 configuration left" in err
    assert md5s(out / "metanav")["episodes.jsonl"] == before["metanav/episodes.jsonl"]


def test_ablate_into_a_run_folder_is_refused(capsys, tmp_path, fake_stack):
    out = tmp_path / "run"
    finished_run(out)
    before = md5s(out)
    rc, _, err = run_cli(capsys, "ablate", "--variants", "metanav", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 2 and "run folder of one evaluation" in one_line_error(err)
    assert md5s(out) == before


def test_results_no_run_wrote_are_not_overwritten(capsys, tmp_path, fake_stack):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.md").write_text("my notes\n")
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "--episodes", "1", *QUIET)
    assert rc == 2 and "report.md" in one_line_error(err)
    assert (out / "report.md").read_text() == "my notes\n" and sorted(os.listdir(out)) == ["report.md"]


def test_demo_of_another_seed_leaves_the_pictures(capsys, tmp_path):
    out = tmp_path / "demo"
    config = demo_config("fast", "metanav", seed=0, subtasks=3, overrides=QUIET)
    run_evaluation(config, out / "run", episodes=F.make_goat_episodes(1), factory=F.FakeFactory())
    (out / "scene").mkdir()
    (out / "scene" / "house_topdown.png").write_bytes(b"the seed-0 house")
    before = md5s(out)
    rc, _, err = run_cli(capsys, "demo", "--out", str(out), "--seed", "1")
    line = one_line_error(err)
    assert rc == 2 and "eval.seed" in line and "different config" in line
    assert md5s(out) == before


def test_shrinking_a_finished_run_is_refused(capsys, tmp_path, fake_stack):
    out = tmp_path / "run"
    finished_run(out, n=3)
    before = md5s(out)
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "--episodes", "2", *QUIET)
    assert rc == 2 and "can grow, not shrink" in one_line_error(err)
    assert md5s(out) == before


# ----------------------------------------------------------------------------------------------
# 5. Errors a person can read
# ----------------------------------------------------------------------------------------------


def test_out_is_a_file(capsys, tmp_path, fake_stack):
    target = tmp_path / "file.txt"
    target.write_text("keep me")
    rc, _, err = run_cli(capsys, "eval", "--out", str(target), *QUIET)
    assert rc == 2 and f"--out {target} is a file" in one_line_error(err)
    rc, _, err = run_cli(capsys, "eval", "--out", str(target / "sub"), *QUIET)
    assert rc == 2 and f"{target} is a file, not a folder" in one_line_error(err)
    assert target.read_text() == "keep me"


def test_missing_parents_are_created(capsys, tmp_path, fake_stack):
    out = tmp_path / "a" / "b" / "c"
    rc, _, err = run_cli(capsys, "eval", "--out", str(out), "--episodes", "1", *QUIET)
    assert rc == 0, err and (out / "summary.json").is_file()


def test_read_only_folder(capsys, tmp_path, fake_stack):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as root: file modes do not stop this user from writing")
        rc, _, err = run_cli(capsys, "eval", "--out", str(ro / "run"), *QUIET)
        line = one_line_error(err)
        assert rc == 2 and str(ro / "run") in line and "choose a folder you can write to" in line
        assert os.listdir(ro) == []
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize(("code", "words"), [
    (errno.ENOSPC, "no space left on the device"),
    (errno.EACCES, "permission denied; choose a folder you can write to"),
    (errno.EROFS, "the file system is read-only; choose a folder you can write to"),
])
def test_write_error_mid_run_is_one_line(capsys, tmp_path, fake_stack, monkeypatch, code, words):
    """A disk that fills (or a folder made read-only) during the run: one line naming the file;
    the episode written before stays and the same command resumes."""
    out = tmp_path / "run"
    real_append = rundir.append_episode
    calls = {"n": 0}

    def append_until_it_fails(fh, records):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(code, os.strerror(code), str(out / "episodes.jsonl"))
        real_append(fh, records)

    monkeypatch.setattr(rundir, "append_episode", append_until_it_fails)
    argv = ["eval", "--out", str(out), "--episodes", "3", *QUIET]
    rc, _, err = run_cli(capsys, *argv)
    line = one_line_error(err)
    assert rc == 4 and words in line and str(out / "episodes.jsonl") in line
    assert len(rundir.read_finished(out / "episodes.jsonl")[0]) == 1  # the episode before stays
    monkeypatch.setattr(rundir, "append_episode", real_append)
    rc, _, err = run_cli(capsys, *argv)
    assert rc == 0, err
    assert len(rundir.read_finished(out / "episodes.jsonl")[0]) == 3


def test_debug_shows_the_traceback(capsys, tmp_path):
    with pytest.raises(Exception, match="sensor image size"):
        main(["--debug", "eval", "--out", str(tmp_path / "x"), "sensor.width=-5"])
    with pytest.raises(Exception, match="sensor image size"):
        main(["eval", "--debug", "--out", str(tmp_path / "x"), "sensor.width=-5"])
    assert not (tmp_path / "x").exists()


class InterruptedFactory(F.FakeFactory):
    """Ctrl-C while the third episode starts."""

    def make_agent(self, config, env, backend, seed):
        self.started = getattr(self, "started", 0) + 1
        if self.started == 3:
            raise KeyboardInterrupt
        return super().make_agent(config, env, backend, seed)


def test_ctrl_c_says_what_is_saved_and_the_same_command_resumes(capsys, tmp_path, monkeypatch, fake_stack):
    out = tmp_path / "run"
    monkeypatch.setattr(harness, "DefaultFactory", InterruptedFactory)
    argv = ["eval", "--out", str(out), "--episodes", "3", *QUIET]
    rc, _, err = run_cli(capsys, *argv)
    line = one_line_error(err)
    assert rc == 130 and "2 finished episodes saved in" in line and str(out) in line and "same command" in line
    monkeypatch.setattr(harness, "DefaultFactory", F.FakeFactory)
    rc, _, err = run_cli(capsys, *argv)
    assert rc == 0, err
    assert len(rundir.read_finished(out / "episodes.jsonl")[0]) == 3
