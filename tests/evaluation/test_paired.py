"""Paired statistics against hand-computed deltas, and ``metanav compare`` on run folders (JSON shape,
refusal of runs that differ, an ablate-style parent folder)."""

from __future__ import annotations

import json

import evalfakes as F
import pytest

from metanav.cli import main
from metanav.config import load_config
from metanav.evaluation.records import SubtaskRecord
from metanav.evaluation.run.harness import run_evaluation
from metanav.evaluation.scoring.paired import compare_records, mcnemar


def _rec(episode: int, subtask: int, success: bool, spl: float, llm: float | None = None) -> SubtaskRecord:
    return SubtaskRecord(
        episode_key=f"s|{episode}", episode_index=episode, episode_id=str(episode), scene_id="s", benchmark="goat",
        subtask_index=subtask, num_subtasks=2, goal_type="object", category="chair", instruction="",
        success=success, spl=spl, distance_to_goal_m=0.0, shortest_path_m=1.0, path_length_m=1.0, steps=1,
        stopped=True, revisit_rate=0.0, oscillations=0, path_redundancy=1.0, llm_match=llm,
        protocols={"paper": {"success": success, "spl": spl}, "official": {"success": False, "spl": 0.0}},
    )


REF = [_rec(0, 0, True, 0.5), _rec(0, 1, False, 0.0), _rec(1, 0, False, 0.0), _rec(1, 1, False, 0.0),
       _rec(2, 0, True, 1.0), _rec(2, 1, True, 0.8)]
CAND = [_rec(0, 0, True, 0.5), _rec(0, 1, True, 0.4), _rec(1, 0, True, 0.6), _rec(1, 1, False, 0.0),
        _rec(2, 0, True, 0.9), _rec(2, 1, True, 0.8)]


def test_paired_deltas_by_hand():
    r = compare_records(REF, CAND, reference_label="full", candidate_label="variant", samples=500)
    assert r["episodes"] == 3 and r["subtasks"] == 6
    sr, spl = r["success_rate"], r["spl"]
    # SR: reference 3/6, candidate 5/6 -> +2/6; SPL diffs (0, .4), (.6, 0), (-.1, 0) -> 0.9 / 6
    assert sr["reference"] == pytest.approx(0.5) and sr["candidate"] == pytest.approx(5 / 6)
    assert sr["delta"] == pytest.approx(2 / 6)
    assert spl["delta"] == pytest.approx(0.15)
    for block in (sr, spl):
        assert block["ci_low"] <= block["delta"] <= block["ci_high"]
    # per-episode SR gains 1/2, 1/2, 0: no resample goes below 0. Per-episode SPL gains .2, .3, -.05:
    # a resample of ep2 three times has probability 1/27 > 2.5%, so the CI reaches below 0: not shown
    assert sr["ci_low"] >= 0.0 and spl["ci_low"] < 0.0 and not spl["shown"]
    # McNemar: discordant subtasks all favour the candidate (2 of 2) -> two-sided p = 0.5
    assert r["mcnemar"] == {"reference_only": 0, "candidate_only": 2, "p_value": pytest.approx(0.5)}
    # both protocols carried by the records are compared; official is 0 everywhere -> delta 0
    assert set(r["by_protocol"]) == {"official", "paper"}
    assert r["by_protocol"]["official"]["success_rate"]["delta"] == 0.0
    assert r["by_protocol"]["paper"]["success_rate"]["delta"] == pytest.approx(2 / 6)
    assert r["llm_match"] is None
    json.dumps(r, allow_nan=False)  # plain JSON


def test_shown_only_when_the_ci_excludes_zero():
    gain = [_rec(e, s, True, 1.0) for e in range(4) for s in range(2)]
    loss = [_rec(e, s, s == 0, 0.5 if s == 0 else 0.0) for e in range(4) for s in range(2)]
    r = compare_records(loss, gain, samples=300)
    assert r["success_rate"]["delta"] == pytest.approx(0.5) and r["success_rate"]["shown"]
    assert r["success_rate"]["ci_low"] == pytest.approx(0.5)  # every episode gains exactly 1/2
    same = compare_records(gain, gain, samples=300)
    assert same["success_rate"]["delta"] == 0.0 and not same["success_rate"]["shown"]
    assert mcnemar({"e": [(a, a) for a in gain]}) == {"reference_only": 0, "candidate_only": 0, "p_value": 1.0}
    one_episode = compare_records(loss[:2], gain[:2], samples=300)
    assert not one_episode["success_rate"]["shown"]  # one episode proves nothing


def test_eqa_llm_match_delta_and_sign_test():
    ref = [_rec(e, 0, True, 1.0, llm) for e, llm in enumerate([0.0, 50.0, 100.0, 25.0])]
    cand = [_rec(e, 0, True, 1.0, llm) for e, llm in enumerate([100.0, 50.0, 100.0, 75.0])]
    r = compare_records(ref, cand, samples=300)
    assert r["llm_match"]["delta"] == pytest.approx(37.5)  # (100 + 0 + 0 + 50) / 4
    assert r["sign_test_llm_match"] == {"positive": 2, "negative": 0, "ties": 2, "p_value": pytest.approx(0.5)}


def _run(folder, label, detour=None, extra=()):
    cfg = load_config("fast", "metanav", ["eval.progress=false", "eval.videos=0", "eval.pictures=0",
                                          "eval.plots=false", *extra])
    episodes = [F.goat_episode(i, [(4.0, 5.0), (4.0, 9.0)]) for i in range(3)]
    return run_evaluation(cfg, folder, episodes=episodes, factory=F.FakeFactory(detour=detour), label=label)


def test_compare_json_paired_by_hand(tmp_path, capsys):
    _run(tmp_path / "exp" / "a", "straight")
    _run(tmp_path / "exp" / "b", "detour", detour=(1.0, 5.0))
    assert main(["compare", str(tmp_path / "exp" / "a"), str(tmp_path / "exp" / "b"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    p = out["paired"]
    assert p["reference"] == "straight" and p["candidate"] == "detour"
    assert p["episodes"] == 3 and p["subtasks"] == 6
    # both succeed everywhere; SPL: 1 vs 5/7 (subtask 1) and 1 vs 4/8 (subtask 2) in every episode
    assert p["success_rate"]["delta"] == 0.0 and not p["success_rate"]["shown"]
    expected = ((5 / 7 - 1) + (0.5 - 1)) / 2
    assert p["spl"]["delta"] == pytest.approx(expected)
    assert p["spl"]["ci_low"] == pytest.approx(expected) and p["spl"]["ci_high"] == pytest.approx(expected)
    assert p["spl"]["shown"]
    assert [r["label"] for r in out["runs"]] == ["straight", "detour"]
    assert out["runs"][0]["protocol"] == "paper" and out["runs"][0]["split"] == "development"
    # an ablate / sweep folder: its runs are compared, rows labelled by configuration name
    assert main(["compare", str(tmp_path / "exp")]) == 0
    text = capsys.readouterr().out
    assert "| straight |" in text and "| detour |" in text and "Paired against **straight**" in text
    # the experiment's own order (its paired.json, written by ablate / sweep) picks the reference
    from metanav.evaluation.scoring.paired import report_paired

    report_paired(tmp_path / "exp", [("detour", tmp_path / "exp" / "b"), ("straight", tmp_path / "exp" / "a")])
    assert main(["compare", str(tmp_path / "exp"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["reference"] == "detour" and again["paired"]["spl"]["delta"] == pytest.approx(-expected)


def test_compare_refuses_runs_that_differ(tmp_path, capsys):
    _run(tmp_path / "a", "short", extra=["agent.max_steps=20"])
    _run(tmp_path / "b", "official", extra=["eval.protocol=official"])
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b")]) != 0
    err = capsys.readouterr().err
    assert "max_steps" in err and "protocol" in err and "success_radius" not in err.split("differ in")[1].split("(")[0]
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--allow-mismatch", "--json"]) == 0
    captured = capsys.readouterr()
    assert "WARNING: runs differ in max_steps" in captured.err
    assert set(json.loads(captured.out)["mismatches"]) == {"protocol", "max_steps"}


def test_compare_out_never_overwrites_a_run_folder(tmp_path, capsys):
    import hashlib

    _run(tmp_path / "a", "straight")
    _run(tmp_path / "b", "detour", detour=(1.0, 5.0))

    def digest(folder):
        return {p.name: hashlib.md5(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}

    before = digest(tmp_path / "a")
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "a")]) != 0
    assert "run folder" in capsys.readouterr().err
    assert digest(tmp_path / "a") == before
    # a folder of its own works, and the same compare may rewrite what it wrote
    for _ in range(2):
        assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(tmp_path / "cmp")]) == 0
    assert (tmp_path / "cmp" / "compare.json").is_file()
