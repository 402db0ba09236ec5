"""The command line refuses early and in one line: the dry run and the real run share one validation,
folders of another command are refused, `view` on a taken port, `--config FILE`, and the small
traps of a command line (a flag and an override that disagree, `--model` without a model backend,
more workers than cores, abbreviated flags)."""

from __future__ import annotations

import argparse
import http.client
import socket
import threading
from pathlib import Path

import evalfakes as F
import pytest
from cli_runner import run_cli
from runfolder_helpers import QUIET, md5s, use_fake_stack
from runfolder_helpers import one_line_error as one_line

from metanav.cli import build_parser
from metanav.config import ConfigError, from_yaml, load_config
from metanav.evaluation.run import harness, rundir
from metanav.evaluation.run.harness import run_evaluation


@pytest.fixture
def fake_stack(monkeypatch: pytest.MonkeyPatch) -> list:
    """The command line runs the fake world: three fake episodes and the stand-in agent."""
    return use_fake_stack(monkeypatch)


# ----------------------------------------------------------------------------------------------
# 1. The dry run and the real run share one validation
# ----------------------------------------------------------------------------------------------

# Each of these used to pass --dry-run and fail the real run only inside its first episode, after
# config.yaml was written (or fails both before anything is written, and must keep doing so).
BAD_RUNS = {
    "agent budget": (["agent.max_steps=0"], "agent.max_steps must be positive"),
    "yolo-world-sam without weights": (["--perception", "yolo-world-sam"], "perception.yolo_world_weights is not set"),
    "yolo-world-sam weights missing": (["--perception", "yolo-world-sam", "perception.yolo_world_weights=/no/yolo.pt",
                                        "perception.sam_weights=/no/sam.pt"], "looked for /no/yolo.pt"),
    "mapping": (["mapping.voxel_size_m=0"], "mapping.voxel_size_m must be positive"),
    "planner": (["planner.sigma_m=0"], "planner.sigma_m must be positive"),
    "reflection": (["reflection.buffer_size=0"], "reflection.buffer_size (K) must be at least 1"),
    "offline reasoning": (["reasoning.unexplored_prior=2"], "reasoning.unexplored_prior must lie in [0, 1]"),
    "gt perception": (["perception.miss_rate=3"], "perception.miss_rate must lie in [0, 1]"),
    "stop radius": (["agent.stop_radius_m=0"], "agent.stop_radius_m must be positive"),
    "vocabulary file": (["perception.vocabulary_file=/no/such/vocabulary.txt"], "perception.vocabulary_file"),
    "benchmark data": (["--data", "/no/such/benchmark"], "does not exist"),
    "camera": (["sensor.width=-5"], "sensor image size must be positive"),
    "workers": (["eval.workers=0"], "eval.workers must be at least 1"),
    "house generator": (["sim.max_rooms=0"], "sim.min_rooms/max_rooms"),
}


@pytest.mark.parametrize("case", sorted(BAD_RUNS))
def test_what_fails_the_real_run_before_its_first_episode_fails_the_dry_run(capsys, tmp_path, case):
    """The real stack (no fakes): the real run refuses with one line and writes nothing, and the dry
    run refuses with the very same line."""
    argv, words = BAD_RUNS[case]
    out = tmp_path / "run"
    rc, _, err = run_cli(capsys, "eval", "--episodes", "1", "--no-progress", "--out", str(out), *argv, *QUIET)
    real = one_line(err)
    assert rc == 2 and words in real, err
    assert not out.exists(), f"the real run wrote {sorted(p.name for p in out.iterdir())} before refusing"
    rc, _, err = run_cli(capsys, "eval", "--dry-run", "--episodes", "1", "--no-progress", "--out", str(out), *argv, *QUIET)
    assert rc == 2 and one_line(err) == real
    assert not out.exists()


def test_openai_without_a_key_fails_both_runs_alike(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    out = tmp_path / "oa"
    results = [run_cli(capsys, "eval", *dry, "--reasoning", "openai", "--episodes", "1", "--out", str(out), *QUIET)
               for dry in ([], ["--dry-run"])]
    assert [rc for rc, _, _ in results] == [2, 2]
    assert one_line(results[0][2]) == one_line(results[1][2]) and "OPENAI_API_KEY" in results[0][2]
    assert not out.exists()


# the stages of harness.preflight_runs, each made to fail in turn
STAGES = ["check_settings", "check_run_dir", "load_episodes", "check_episodes", "factory preflight"]


class RefusingFactory(F.FakeFactory):
    def preflight(self, config):
        raise ConfigError("refused by factory preflight")


@pytest.mark.parametrize("stage", STAGES)
def test_every_stage_of_the_shared_validation_fails_both_runs(capsys, tmp_path, monkeypatch, fake_stack, stage):
    """Whatever the real run checks before its first episode goes through ``preflight_runs``, and a
    failure at any of its stages fails the dry run, eval's and sweep's, the same way; nothing is written."""
    def refuse(*args, **kwargs):
        raise ConfigError(f"refused by {stage}")

    if stage == "factory preflight":
        monkeypatch.setattr(harness, "DefaultFactory", RefusingFactory)
    elif stage == "check_run_dir":
        monkeypatch.setattr(rundir, "check_run_dir", refuse)
    else:
        monkeypatch.setattr(harness, stage, refuse)
    out = tmp_path / "run"
    for dry in ([], ["--dry-run"]):
        rc, _, err = run_cli(capsys, "eval", *dry, "--episodes", "2", "--out", str(out), *QUIET)
        assert rc == 2 and one_line(err).endswith(f"refused by {stage}"), (dry, err)
        rc, _, err = run_cli(capsys, "sweep", *dry, "--param", "alpha", "--values", "0.5,1", "--episodes", "2",
                             "--out", str(out), *QUIET)
        assert rc == 2 and one_line(err).endswith(f"refused by {stage}"), (dry, err)
        assert not out.exists()


def test_the_real_run_writes_only_after_the_shared_validation(capsys, tmp_path, monkeypatch, fake_stack):
    out = tmp_path / "run"
    calls = []
    checks = harness.preflight_runs
    prepare = rundir.prepare_run_dir

    def spy_checks(items, **kwargs):
        if not out.exists() or (out / "episodes.jsonl").is_file():  # fresh, or the first run finished
            calls.append("checks")
        else:
            calls.append("checks after a write")
        return checks(items, **kwargs)

    def spy_prepare(folder, config):
        calls.append("write")
        return prepare(folder, config)

    monkeypatch.setattr(harness, "preflight_runs", spy_checks)
    monkeypatch.setattr(rundir, "prepare_run_dir", spy_prepare)
    rc, _, err = run_cli(capsys, "eval", "--episodes", "2", "--out", str(out), *QUIET)
    assert rc == 0, err
    assert calls == ["checks", "write"]
    calls.clear()
    rc, out_text, err = run_cli(capsys, "eval", "--dry-run", "--episodes", "3", "--out", str(out), *QUIET)
    assert rc == 0 and calls == ["checks"] and "resumes or grows a run with 2 finished" in out_text


def test_a_sweep_checks_every_value_before_running_the_first(capsys, tmp_path):
    """The real stack: the second value is bad, so nothing runs — before, the first ran to the end."""
    out = tmp_path / "sweep"
    rc, _, err = run_cli(capsys, "sweep", "--param", "max_steps", "--values", "5,0", "--episodes", "1",
                         "--no-progress", "--out", str(out), *QUIET)
    assert rc == 2 and "agent.max_steps must be positive" in one_line(err)
    assert not out.exists()


# ----------------------------------------------------------------------------------------------
# 2. A comparison folder is not a run folder, and the other way round
# ----------------------------------------------------------------------------------------------


def test_eval_and_experiments_refuse_a_comparison_folder_and_compare_refuses_theirs(capsys, tmp_path, fake_stack):
    eps = F.make_goat_episodes(2)
    for name in ("a", "b"):
        run_evaluation(load_config("fast", "metanav", [*QUIET, "eval.episodes=2"]), tmp_path / name, episodes=eps,
                       factory=F.FakeFactory(), label=name)
    cmp = tmp_path / "cmp"
    rc, _, err = run_cli(capsys, "compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(cmp))
    assert rc == 0, err
    assert (cmp / "report.html").is_file() and (cmp / rundir.COMPARISON_FILE).is_file()
    before = md5s(cmp)
    for argv in (["eval", "--episodes", "2"], ["eval", "--dry-run", "--episodes", "2"],
                 ["ablate", "--variants", "metanav", "--episodes", "2"],
                 ["sweep", "--param", "alpha", "--values", "0.5,1", "--episodes", "2"]):
        rc, _, err = run_cli(capsys, *argv, "--out", str(cmp), *QUIET)
        line = one_line(err)
        assert rc == 2 and "comparison written by metanav compare" in line and str(cmp) in line, argv
    assert md5s(cmp) == before
    # the other way round: compare --out a run folder or an experiment folder
    before = md5s(tmp_path / "a")
    rc, _, err = run_cli(capsys, "compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "a"))
    assert rc == 2 and "run folder of one evaluation" in one_line(err)
    assert md5s(tmp_path / "a") == before
    # a page that nothing of ours wrote is refused by eval too
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.html").write_text("<p>my page</p>")
    rc, _, err = run_cli(capsys, "eval", "--episodes", "1", "--out", str(mine), *QUIET)
    assert rc == 2 and "report.html" in one_line(err)
    assert (mine / "report.html").read_text() == "<p>my page</p>"


def test_page_file_names_agree():
    from metanav.viz.html import PAGE_FILE

    assert rundir.PAGE_FILE == PAGE_FILE


# ----------------------------------------------------------------------------------------------
# 3. view: a taken port in one line; the root address opens the page
# ----------------------------------------------------------------------------------------------


def _fake_run(folder: Path) -> None:
    run_evaluation(load_config("fast", "metanav", [*QUIET, "eval.episodes=1"]), folder,
                   episodes=F.make_goat_episodes(1), factory=F.FakeFactory())


def test_view_on_a_taken_port_says_so_in_one_line(capsys, tmp_path):
    run = tmp_path / "run"
    _fake_run(run)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        rc, _, err = run_cli(capsys, "view", str(run), "--port", str(port))
    line = one_line(err)
    assert rc == 2 and f"port {port}" in line and "--port 0" in line
    rc, _, err = run_cli(capsys, "view", str(run), "--port", "70000")
    assert rc == 2 and "not a port number" in err


def test_view_root_redirects_to_the_page(tmp_path):
    from metanav.commands.view import make_server, prepare_page

    run = tmp_path / "run"
    _fake_run(run)
    page = prepare_page(run)
    server = make_server(run, 0, page.name)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        port = server.server_address[1]
        for method in ("GET", "HEAD"):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            conn.request(method, "/")
            resp = conn.getresponse()
            resp.read()
            assert resp.status == 302 and resp.getheader("Location") == "/report.html", method
            conn.close()
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", "/report.html")
        resp = conn.getresponse()
        assert resp.status == 200 and b"<html" in resp.read().lower()
        conn.close()
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


# ----------------------------------------------------------------------------------------------
# 5. --config FILE: a saved config as the base
# ----------------------------------------------------------------------------------------------


def test_config_file_grows_its_own_run(capsys, tmp_path, fake_stack):
    """`metanav eval --config RUN/config.yaml --episodes N --out RUN` grows RUN, with RUN's settings."""
    run = tmp_path / "run"
    rc, _, err = run_cli(capsys, "eval", "--episodes", "2", "--out", str(run), "planner.alpha=0.7", *QUIET)
    assert rc == 0, err
    first = (run / "episodes.jsonl").read_text()
    rc, out, err = run_cli(capsys, "eval", "--config", str(run / "config.yaml"), "--episodes", "3", "--out", str(run))
    assert rc == 0, err
    assert len(rundir.read_finished(run / "episodes.jsonl")[0]) == 3
    assert (run / "episodes.jsonl").read_text().startswith(first)  # the first two are kept, one appended
    saved = from_yaml((run / "config.yaml").read_text())
    assert saved.eval.episodes == 3 and saved.planner.alpha == 0.7
    # a folder works as well as its config.yaml; flags and overrides apply on top of it
    rc, out, err = run_cli(capsys, "eval", "--config", str(run), "--print-config", "--seed", "4", "planner.beta=0.25")
    assert rc == 0, err
    shown = from_yaml(out)
    assert shown.planner.alpha == 0.7 and shown.planner.beta == 0.25 and shown.eval.seed == 4


def test_config_file_keeps_its_benchmark_agent_and_preset(capsys, tmp_path):
    saved = load_config("paper", "no-reflection", ["eval.benchmark=ovon"])
    path = tmp_path / "config.yaml"
    path.write_text(rundir.to_yaml(saved))
    rc, out, err = run_cli(capsys, "eval", "--config", str(path), "--print-config")
    assert rc == 0, err
    assert from_yaml(out) == saved
    rc, out, err = run_cli(capsys, "eval", "--config", str(path), "--benchmark", "goat", "--print-config")
    assert rc == 0 and from_yaml(out).eval.benchmark == "goat"
    rc, out, err = run_cli(capsys, "eval", "--config", str(path), "--dry-run", "--episodes", "1",
                           "--out", str(tmp_path / "run"))
    assert rc == 0, err
    assert "on ovon" in out and "agent no-reflection, preset paper" in out


@pytest.mark.parametrize(("text", "words"), [
    (None, "does not exist"),
    ("planner: [unclosed\n", "is not valid YAML at line"),
    ("- 1\n- 2\n", "holds no settings"),
    ("", "holds no settings"),
    ("planner:\n  alpah: 1\n", "there is no setting planner.alpah; did you mean planner.alpha?"),
    ("planner:\n  alpha: fast\n", "planner.alpha takes a number"),
    (b"\xff\xfe\x00garbage", "is not a text file"),
])
def test_a_missing_or_corrupt_config_file_is_one_line(capsys, tmp_path, text, words):
    path = tmp_path / "config.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    elif text is not None:
        path.write_text(text)
    rc, _, err = run_cli(capsys, "eval", "--config", str(path), "--out", str(tmp_path / "run"))
    line = one_line(err)
    assert rc == 2 and words in line and str(path) in line
    assert not (tmp_path / "run").exists()


def test_config_file_with_preset_or_another_agent_is_refused(capsys, tmp_path):
    path = tmp_path / "config.yaml"
    path.write_text(rundir.to_yaml(load_config("fast", "no-reflection")))
    rc, _, err = run_cli(capsys, "eval", "--config", str(path), "--preset", "paper", "--print-config")
    assert rc == 2 and "drop --preset" in one_line(err)
    rc, _, err = run_cli(capsys, "eval", "--config", str(path), "--agent", "greedy-vlm", "--print-config")
    assert rc == 2 and "agent no-reflection, not greedy-vlm" in one_line(err)
    rc, out, err = run_cli(capsys, "eval", "--config", str(path), "--agent", "no-reflection", "--print-config")
    assert rc == 0, err
    rc, _, err = run_cli(capsys, "ablate", "--config", str(path), "--variants", "metanav,no-summary", "--print-config")
    assert rc == 2 and "config.yaml of a metanav run" in one_line(err)
    # an ablation on a metanav run's settings: each variant on top of them
    path.write_text(rundir.to_yaml(load_config("fast", "metanav", ["planner.alpha=0.3"])))
    rc, out, err = run_cli(capsys, "ablate", "--config", str(path), "--variants", "metanav,greedy-vlm", "--print-config")
    assert rc == 0, err
    assert out.count("alpha: 0.3") == 2 and "selection: greedy" in out


# ----------------------------------------------------------------------------------------------
# 8. Small traps of a command line
# ----------------------------------------------------------------------------------------------


def test_model_without_a_model_backend_is_refused(capsys, tmp_path):
    rc, _, err = run_cli(capsys, "eval", "--model", "gpt-4o", "--out", str(tmp_path / "x"))
    line = one_line(err)
    assert rc == 2 and "--model gpt-4o" in line and "--reasoning openai" in line
    assert not (tmp_path / "x").exists()
    rc, out, err = run_cli(capsys, "eval", "--model", "gpt-4o", "--reasoning", "openai", "--print-config")
    assert rc == 0 and "model: gpt-4o" in out, err


@pytest.mark.parametrize(("argv", "words"), [
    (["--episodes", "5", "eval.episodes=10"], "--episodes 5 and eval.episodes=10 set eval.episodes"),
    (["eval.seed=1", "--seed", "2"], "--seed 2 and eval.seed=1 set eval.seed"),
    (["--no-progress", "eval.progress=true"], "--no-progress and eval.progress=true set eval.progress"),
    (["--reasoning", "openai", "reasoning.backend=offline"], "set reasoning.backend"),
    (["--data", "/tmp", "eval.data=/elsewhere"], "set eval.data"),
])
def test_a_flag_and_an_override_that_disagree_are_refused(capsys, tmp_path, argv, words):
    rc, _, err = run_cli(capsys, "eval", "--out", str(tmp_path / "x"), *argv)
    line = one_line(err)
    assert rc == 2 and words in line and "give it once" in line
    assert not (tmp_path / "x").exists()


def test_a_flag_and_an_override_that_agree_are_fine(capsys, tmp_path):
    rc, out, err = run_cli(capsys, "eval", "--episodes", "5", "eval.episodes=5", "--data", str(tmp_path),
                           f"eval.data={tmp_path}/.", "--print-config")
    assert rc == 0, err
    assert from_yaml(out).eval.episodes == 5


def test_sweep_refuses_an_override_of_the_swept_setting(capsys, tmp_path):
    rc, _, err = run_cli(capsys, "sweep", "--param", "alpha", "--values", "0.5,1", "planner.alpha=0.3",
                         "--out", str(tmp_path / "s"))
    line = one_line(err)
    assert rc == 2 and "planner.alpha=0.3 sets planner.alpha, which --param alpha sets itself" in line
    assert not (tmp_path / "s").exists()


def test_more_workers_than_cores_is_one_warning(capsys, monkeypatch):
    from metanav.evaluation.run import workers

    monkeypatch.setattr(workers, "available_cores", lambda: 2)
    rc, out, err = run_cli(capsys, "eval", "--workers", "3", "--print-config")
    assert rc == 0 and "workers: 3" in out
    assert "warning: 3 workers on 2 CPU cores" in one_line(err) and "--workers 2" in err
    rc, out, err = run_cli(capsys, "sweep", "--param", "alpha", "--values", "0.5,1,2", "eval.workers=4", "--print-config")
    assert rc == 0 and "warning: 4 workers on 2 CPU cores" in one_line(err)  # once, not once per value
    rc, _, err = run_cli(capsys, "eval", "--workers", "2", "--print-config")
    assert rc == 0 and err == ""


def _parsers(parser: argparse.ArgumentParser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def test_no_parser_takes_abbreviated_flags(capsys):
    parsers = list(_parsers(build_parser()))
    assert len(parsers) > 5 and all(p.allow_abbrev is False for p in parsers)
    rc, _, err = run_cli(capsys, "eval", "--epi", "3", "--print-config")
    assert rc == 2 and "unrecognized arguments: --epi" in err
    rc, _, err = run_cli(capsys, "view", "somewhere", "--po", "1")
    assert rc == 2 and "--po" in err
