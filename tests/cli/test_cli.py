"""The command line: bad input fails with a clear message before any episode runs; compare prints
a side-by-side table of finished runs."""

from __future__ import annotations

import evalfakes as F
import pytest
from cli_runner import run_cli as _run

from metanav.config import from_yaml, load_config
from metanav.evaluation.run.harness import run_evaluation


def test_unknown_benchmark(capsys):
    rc, _, err = _run(capsys, "eval", "--benchmark", "nope")
    assert rc == 2 and "invalid choice: 'nope'" in err


def test_unknown_agent(capsys, tmp_path):
    rc, _, err = _run(capsys, "eval", "--agent", "no-such-agent", "--out", str(tmp_path / "x"))
    assert rc == 2 and "unknown agent 'no-such-agent'" in err and "metanav" in err
    assert not (tmp_path / "x").exists()


def test_override_of_missing_key(capsys, tmp_path):
    rc, _, err = _run(capsys, "eval", "--out", str(tmp_path / "x"), "planner.no_such_key=3")
    assert rc == 2 and "no_such_key" in err
    rc, _, err = _run(capsys, "eval", "--out", str(tmp_path / "x"), "planner.alpha")
    assert rc == 2 and "key=value" in err
    assert not (tmp_path / "x").exists()


def test_output_folder_of_another_config(capsys, tmp_path):
    out = tmp_path / "run"
    flags = ["eval.benchmark=goat", "eval.episodes=1", "eval.progress=false", "eval.pictures=0", "eval.videos=0"]
    run_evaluation(load_config("fast", "metanav", flags), out, episodes=F.make_goat_episodes(1), factory=F.FakeFactory())
    before = (out / "episodes.jsonl").read_text()
    rc, _, err = _run(capsys, "eval", "--episodes", "1", "--out", str(out), "--no-progress", "planner.alpha=0.7")
    assert rc == 2 and "different config" in err and "planner.alpha" in err
    assert (out / "episodes.jsonl").read_text() == before


def test_sweep_and_ablate_bad_input(capsys, tmp_path):
    rc, _, err = _run(capsys, "sweep", "--param", "nonsense", "--values", "1,2", "--out", str(tmp_path / "s"))
    assert rc == 2 and "unknown sweep parameter 'nonsense'" in err
    rc, _, err = _run(capsys, "sweep", "--param", "planner.no_key", "--values", "1,2", "--out", str(tmp_path / "s"))
    assert rc == 2 and "no_key" in err
    rc, _, err = _run(capsys, "ablate", "--variants", "metanav,bogus", "--out", str(tmp_path / "a"))
    assert rc == 2 and "unknown agent 'bogus'" in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "s").exists()


def test_compare_prints_side_by_side(capsys, tmp_path):
    flags = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=50"]
    eps = F.make_goat_episodes(3)
    run_evaluation(load_config("fast", "metanav", flags), tmp_path / "good", episodes=eps, factory=F.FakeFactory(), label="straight")
    run_evaluation(load_config("fast", "metanav", flags), tmp_path / "bad", episodes=eps,
                   factory=F.FakeFactory(give_up_after=2), label="quitter")
    rc, out, _ = _run(capsys, "compare", str(tmp_path / "good"), str(tmp_path / "bad"), "--out", str(tmp_path / "cmp"))
    assert rc == 0
    straight = [line for line in out.splitlines() if line.startswith("| straight")]
    quitter = [line for line in out.splitlines() if line.startswith("| quitter")]
    assert len(straight) == 1 and "100.0 [100.0, 100.0]" in straight[0]
    assert quitter  # its side-by-side row (and its paired row against the first run)
    assert (tmp_path / "cmp" / "compare.md").is_file() and (tmp_path / "cmp" / "compare_sr_spl.png").is_file()
    rc, _, err = _run(capsys, "compare", str(tmp_path / "nothing-here"))
    assert rc == 2 and "nothing-here" in err and "Traceback" not in err


def test_real_files_switch_to_habitat_and_fail_clearly_without_it(capsys, tmp_path, shared_benchmarks):
    try:
        import habitat_sim  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("habitat-sim is installed: the real run would start")
    data = shared_benchmarks / "goat_bench" / "val_unseen"
    rc, _, err = _run(capsys, "eval", "--benchmark", "goat", "--data", str(data), "--episodes", "1",
                      "--out", str(tmp_path / "real"))
    assert rc == 2 and "habitat-sim" in err
    assert not (tmp_path / "real").exists()
    rc, _, err = _run(capsys, "eval", "--benchmark", "goat", "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "r2"))
    assert rc == 2 and "does not exist" in err


def test_openai_without_key_fails_before_any_episode(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    rc, _, err = _run(capsys, "eval", "--reasoning", "openai", "--episodes", "1", "--workers", "2",
                      "--out", str(tmp_path / "oa"))
    assert rc == 2 and "OPENAI_API_KEY" in err
    assert not (tmp_path / "oa").exists()


# ----------------------------------------------------------------------------------------------
# The command line feels like the field's tools
# ----------------------------------------------------------------------------------------------


def test_top_level_help_and_version(capsys):
    rc, out, _ = _run(capsys, "--help")
    assert rc == 0 and "training-free vision-language navigation agent" in out and "metanav demo" in out
    rc, out, _ = _run(capsys, "--version")
    assert rc == 0 and out.startswith("metanav ") and "code " in out


def test_every_subcommand_help_shows_defaults_and_an_example(capsys):
    from metanav.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in sub.choices:
        rc, out, _ = _run(capsys, name, "--help")
        assert rc == 0, name
        assert "example:\n  metanav " + name in out, f"{name} --help has no example"
        for action in sub.choices[name]._actions:
            if action.option_strings and action.default not in (None, False, "==SUPPRESS==") and action.help:
                assert "default" in action.help, f"{name} {action.option_strings[0]} does not show its default"
    rc, out, _ = _run(capsys, "eval", "--help")
    assert "(default: 10)" in out and "(default: goat)" in out and "(default: fast)" in out


def test_print_config_prints_the_resolved_config(capsys, tmp_path):
    rc, out, _ = _run(capsys, "eval", "--print-config", "--episodes", "3", "--out", str(tmp_path / "x"), "planner.alpha=0.25")
    assert rc == 0 and "alpha: 0.25" in out and "episodes: 3" in out
    config = from_yaml(out)
    assert config.planner.alpha == 0.25
    rc, out, _ = _run(capsys, "ablate", "--print-config", "--variants", "metanav,no-reflection")
    assert rc == 0 and "# no-reflection" in out and out.count("planner:") == 2
    assert not (tmp_path / "x").exists()


def test_overrides_may_stand_between_and_after_options(capsys, tmp_path):
    rc, out, err = _run(capsys, "eval", "planner.alpha=0.25", "--out", str(tmp_path / "x"), "agent.max_steps=7",
                        "--episodes", "3", "--print-config")
    assert rc == 0, err
    config = from_yaml(out)
    assert config.planner.alpha == 0.25 and config.agent.max_steps == 7 and config.eval.episodes == 3
    rc, _, err = _run(capsys, "eval", "--out", str(tmp_path / "x"), "--no-such-flag", "--print-config")
    assert rc == 2 and "unrecognized arguments: --no-such-flag" in err
    rc, _, err = _run(capsys, "eval", "--out", str(tmp_path / "x"), "stray", "--print-config")
    assert rc == 2 and "'stray' is not of the form key=value" in err
    assert not (tmp_path / "x").exists()


def test_dry_run_checks_everything_and_writes_nothing(capsys, tmp_path):
    out_dir = tmp_path / "run"
    rc, out, err = _run(capsys, "eval", "--dry-run", "--episodes", "2", "--out", str(out_dir), "sim.max_rooms=5")
    assert rc == 0, err
    assert "would run 2 episodes of 2 on goat" in out and str(out_dir) in out and "a new run" in out
    assert not out_dir.exists()
    rc, _, err = _run(capsys, "eval", "--dry-run", "--data", str(tmp_path / "nowhere"), "--out", str(out_dir))
    assert rc == 2 and "does not exist" in err
    flags = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20"]
    run_evaluation(load_config("fast", "metanav", [*flags, "eval.episodes=2"]), out_dir,
                   episodes=F.make_goat_episodes(2), factory=F.FakeFactory())
    rc, _, err = _run(capsys, "eval", "--dry-run", "--episodes", "2", "--out", str(out_dir), "planner.alpha=0.3")
    assert rc == 2 and "different config" in err


@pytest.mark.parametrize(("override", "words"), [
    ("sensor.width=abc", "sensor.width takes a whole number (e.g. 3), not 'abc'"),
    ("planner.alpha=fast", "planner.alpha takes a number (e.g. 0.5), not 'fast'"),
    ("eval.progress=maybe", "eval.progress takes true or false, not 'maybe'"),
    ("planner.alpah=1", "there is no setting planner.alpah; did you mean planner.alpha?"),
    ("planner=3", "planner is a section, not a single value"),
    ("qqq.x=1", "there is no setting qqq; the top level has: preset, sensor"),
])
def test_override_errors_in_plain_words(capsys, tmp_path, override, words):
    rc, _, err = _run(capsys, "eval", "--out", str(tmp_path / "x"), override)
    assert rc == 2 and f"override {override}: {words}" in err
    for internal in ("full_key", "object_type", "reference_type", "ListConfig", "Integer"):
        assert internal not in err
    assert not (tmp_path / "x").exists()


def test_one_episode_reads_right(tmp_path):
    from metanav.evaluation.run.experiments import write_combined

    flags = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=20"]
    summary = run_evaluation(load_config("fast", "metanav", [*flags, "eval.episodes=1"]), tmp_path / "r",
                             episodes=F.make_goat_episodes(1), factory=F.FakeFactory())
    write_combined(tmp_path / "c", "one", [("a", summary)], "configuration")
    text = (tmp_path / "c" / "report.md").read_text()
    assert "Each row: 1 episode (" in text
    assert "1 episodes" not in text and "1 episodes" not in (tmp_path / "r" / "report.md").read_text()


def test_building_the_parser_imports_no_heavy_library():
    """`metanav --help`, `compare` and every command's argument parsing run before any model or
    simulator is needed; the openai client, torch, Open3D and matplotlib cost 1–8 s to import each,
    so they load only where a command uses them (a fresh interpreter, since tests import them all)."""
    import subprocess
    import sys

    heavy = ("openai", "torch", "sentence_transformers", "open3d", "matplotlib", "cv2")
    code = ("import sys; from metanav.cli import build_parser; build_parser(); "
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == ""


def test_compare_plots_sensitivity_from_one_run_per_value(capsys, tmp_path):
    """Figures 5–6 on report seeds: one eval per value, then compare reads each run's value from
    its config.yaml and plots them in value order; a repeated value or a missing --out is refused."""
    flags = ["eval.progress=false", "eval.pictures=0", "eval.videos=0", "eval.plots=false", "eval.bootstrap_samples=50"]
    eps = F.make_goat_episodes(2)
    for n in (3, 1, 5):
        cfg = load_config("fast", "metanav", [*flags, f"planner.replan_interval={n}"])
        run_evaluation(cfg, tmp_path / f"replan_{n}", episodes=eps, factory=F.FakeFactory(), label=f"n{n}")
    runs = [str(tmp_path / f"replan_{n}") for n in (3, 1, 5)]
    rc, _, err = _run(capsys, "compare", *runs, "--sensitivity", "replan_interval", "--out", str(tmp_path / "cmp"))
    assert rc == 0, err
    assert (tmp_path / "cmp" / "sensitivity_replan_interval.png").stat().st_size > 0
    from metanav.commands.compare import sensitivity_points, setting_of

    assert [setting_of(tmp_path / f"replan_{n}", "planner.replan_interval") for n in (1, 3, 5)] == [1, 3, 5]
    points = sensitivity_points("replan_interval", [tmp_path / f"replan_{n}" for n in (3, 1, 5)])
    assert [(v, d.name) for v, d in points] == [(1, "replan_1"), (3, "replan_3"), (5, "replan_5")]
    rc, _, err = _run(capsys, "compare", runs[0], runs[0], "--allow-mismatch", "--sensitivity", "replan_interval",
                      "--out", str(tmp_path / "cmp2"))
    assert rc == 2 and "share a value of planner.replan_interval" in err
    rc, _, err = _run(capsys, "compare", *runs, "--sensitivity", "replan_interval")
    assert rc == 2 and "give --out" in err
    rc, _, err = _run(capsys, "compare", *runs, "--sensitivity", "perception.ignore_categories", "--out", str(tmp_path / "cmp5"))
    assert rc == 2 and "not one value" in err
    rc, _, err = _run(capsys, "compare", *runs, "--sensitivity", "no_such_knob", "--out", str(tmp_path / "cmp3"))
    assert rc == 2 and "unknown sweep parameter 'no_such_knob'" in err
    (tmp_path / "replan_5" / "config.yaml").write_text("planner: [unclosed\n")
    rc, _, err = _run(capsys, "compare", *runs, "--sensitivity", "replan_interval", "--out", str(tmp_path / "cmp4"))
    assert rc == 2 and "config.yaml" in err and "Traceback" not in err
    assert not (tmp_path / "cmp4").exists()  # refused before anything was written
