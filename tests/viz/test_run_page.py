"""report.html: written by every run, self-contained, readable in a real browser (headless Chromium),
and still useful on a damaged run folder.

The browser tests need Debian's ``chromium`` (installed by ``scripts/ensure_system_deps.py``); where it
cannot be had they skip and say so.
"""

from __future__ import annotations

import json
import re
import threading
import urllib.request
from pathlib import Path
from urllib.parse import quote

import evalfakes as F
import numpy as np
import pytest
from PIL import Image

from metanav.cli import main
from metanav.config import load_config
from metanav.evaluation.run import rundir
from metanav.evaluation.run.harness import run_evaluation
from metanav.viz.html import PAGE_FILE, write_comparison_page, write_run_page_from_folder
from metanav.viz.html.browser import dump_dom, find_chromium, page_url, screenshot

needs_chromium = pytest.mark.skipif(
    find_chromium() is None,
    reason="no Chromium on PATH: run `python scripts/ensure_system_deps.py` (Debian package chromium) to test "
    "report.html in a real browser",
)


def _fake_config(*extra: str):
    return load_config("fast", "metanav", ["eval.progress=false", "eval.videos=0", "eval.pictures=0",
                                           "eval.plots=false", "eval.bootstrap_samples=50", *extra])


@pytest.fixture(scope="module")
def real_run(tmp_path_factory) -> Path:
    """One GOAT episode of the real stack (embedded house, offline MetaNav), short subtasks."""
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--out", str(out), "--subtasks", "2", "agent.max_steps=5"]) == 0
    return out / "run"


def _records(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / rundir.EPISODES_FILE).read_text().splitlines()]


def _subtask_hash(record: dict) -> str:
    return "subtask=" + quote(f"{record['episode_key']}#{record['subtask_index']}", safe="")


def test_real_records_log_decisions_with_the_terms_of_u(real_run):
    frontier = [d for r in _records(real_run) for d in r["decisions"] if d["phase"] == "frontier"]
    assert frontier, "the agent chose no frontier in 2 subtasks"
    d = frontier[0]
    assert str(d["winner"]) in d["scores"] and d["candidates"] >= len(d["scores"]) >= 1
    for terms in d["scores"].values():
        assert {"s_sem", "c_geo", "p_ep", "U"} <= set(terms)
    assert str(d["winner"]) in d["frontier_xz"] and len(d["frontier_xz"][str(d["winner"])]) == 2
    assert isinstance(d["step"], int) and d["why"]


def test_page_is_self_contained(real_run):
    html = (real_run / PAGE_FILE).read_text(encoding="utf-8")
    assert "<script src" not in html and "<link" not in html  # CSS and script inlined
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", html), "the page reaches out to the network"
    for src in re.findall(r'src="([^"]+)"', html):
        assert (real_run / src).is_file(), f"the page shows {src}, which is not in the folder"
    stem = next((real_run / "pictures").glob("*_frames"))
    assert sorted(p.name for p in stem.iterdir())[:1] == ["s0_000.jpg"]  # per-step frames beside it


@needs_chromium
def test_page_in_chromium_table_map_decisions_and_filter(real_run, tmp_path):
    records = _records(real_run)
    page = real_run / PAGE_FILE
    dom = dump_dom(page_url(page, _subtask_hash(records[0])))
    assert 'data-ready="1"' in dom, "the page's script did not finish"
    body = dom.split('id="subtask-table"', 1)[1].split("</table>", 1)[0]
    assert body.count("<tr data-id=") == len(records)  # one row per subtask
    view = dom.split('id="subtask-view"', 1)[1]
    assert '<svg' in view and 'class="map"' in view and "agent" in view  # the step map
    decision = view.split('id="decision-view"', 1)[1].split('class="view-grid"', 1)[0]
    assert "s_sem" in decision and "p_ep" in decision and "(chosen)" in decision  # U's terms, f*
    assert 'class="frame"' in view  # what the agent saw

    # filtering: only the second subtask's goal type, given in the address as a person would share it
    wanted = records[1]["goal_type"]
    dom = dump_dom(page_url(page, f"goal_type={wanted}"))
    rows = re.findall(r'<tr data-id="[^"]+" data-goal_type="([^"]+)"[^>]*?( hidden="")?>', dom)
    assert rows and all((g == wanted) != bool(h) for g, h in rows)
    n = sum(1 for r in records if r["goal_type"] == wanted)
    assert f"showing {n} of {len(records)} subtasks" in dom

    run_png = screenshot(page_url(page), tmp_path / "run.png", height=1400)
    view_png = screenshot(page_url(page, _subtask_hash(records[0])), tmp_path / "view.png", height=1400)
    for png in (run_png, view_png):
        assert np.asarray(Image.open(png).convert("L"), dtype=float).std() > 10, f"{png.name} is blank"


def _fake_run(out: Path, n: int = 3, *extra: str, **factory) -> dict:
    return run_evaluation(_fake_config(*extra), out, episodes=F.make_goat_episodes(n), factory=F.FakeFactory(**factory))


def test_damaged_folder_still_renders_and_says_what_is_missing(tmp_path):
    run = tmp_path / "run"
    _fake_run(run, 3, "eval.pictures=1")
    log = run / rundir.EPISODES_FILE
    lines = log.read_text().splitlines()
    first = json.loads(lines[0])
    first["trajectory"] = []  # an episode with no trajectory
    torn = lines[-1][: len(lines[-1]) // 2]  # a torn last record (killed while writing)
    damaged = "\n".join([json.dumps(first), *lines[1:-1], torn])
    log.write_text(damaged)
    next(run.glob("pictures/*_map.png")).unlink()  # a missing picture
    page = write_run_page_from_folder(run)
    html = page.read_text()
    assert "torn last record" in html and f"line {len(lines)}" in html
    assert "without a trajectory" in html
    assert "3 of 3 episodes have no map picture" in html  # the first one's was deleted, the others never drawn
    assert "pictures/0000_room_0_map.png" in html
    assert log.read_text() == damaged, "viewing must not rewrite the run's log"


@needs_chromium
def test_damaged_folder_in_chromium_names_the_missing_picture(tmp_path):
    run = tmp_path / "run"
    _fake_run(run, 2, "eval.pictures=1")
    next(run.glob("pictures/*_map.png")).unlink()
    first = _records(run)[0]
    dom = dump_dom(page_url(write_run_page_from_folder(run), _subtask_hash(first)))
    assert 'data-ready="1"' in dom and "missing picture: pictures/0000_room_0_map.png" in dom


def test_eqa_page_speaks_of_questions_answers_and_marks(tmp_path):
    from metanav.evaluation.run.harness import backend_judge
    from metanav.evaluation.run.runner import run_episode
    from metanav.evaluation.scoring.report import write_outputs

    run = tmp_path / "eqa"
    config = _fake_config("eval.benchmark=eqa")
    records = run_episode(F.FakeEnv(), F.StandInAgent(), F.eqa_episode(0, (4.0, 4.0), "blue", 6.0), config,
                          judge=backend_judge(F.FakeBackend()))
    run.mkdir()
    write_outputs(run, config, records, "metanav")
    html = (run / PAGE_FILE).read_text()
    assert ">question<" in html and ">answer<" in html and "judge mark" in html and ">success<" not in html
    assert "1 episode," in html


def test_comparison_page_shows_paired_delta_and_links_into_each_run(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    _fake_run(a, 3, detour=(9, 1))
    _fake_run(b, 3)
    paired = {"paired": {"B": {"success_rate": {"delta": 0.25, "ci_low": 0.05, "ci_high": 0.5},
                               "spl": {"delta": -0.1, "ci_low": -0.3, "ci_high": 0.1}, "episodes": 3, "subtasks": 6}}}
    page = write_comparison_page(tmp_path / "cmp", [("A", a), ("B", b)], paired, title="A vs B")
    html = page.read_text()
    assert "+25.0 [+5.0, +50.0]" in html and 'class="delta-pos"' in html  # CI excludes 0: coloured
    assert "-10.0 [-30.0, +10.0]" in html  # CI spans 0: plain
    links = re.findall(r'href="([^"#]+)#subtask=([^"]+)"', html)
    assert {Path(p).parent.name for p, _ in links} == {"a", "b"} and len(links) == 6  # 3 episodes × 2 runs
    for rel, _ in links:
        assert (page.parent / rel).resolve().is_file()


def test_view_serves_the_folder_on_localhost(tmp_path):
    from metanav.commands.view import make_server, prepare_page

    run = tmp_path / "run"
    _fake_run(run, 1)
    (run / PAGE_FILE).unlink()
    prepare_page(run)  # rebuilt from the records
    server = make_server(run, 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        host, port = server.server_address[:2]
        assert host == "127.0.0.1"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/{PAGE_FILE}", timeout=10) as resp:
            assert resp.status == 200 and b"Every subtask" in resp.read()
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)
    with pytest.raises(ValueError, match="not a metanav run folder"):
        prepare_page(tmp_path)


def test_failure_causes_table_and_filter_values(tmp_path):
    run = tmp_path / "run"
    summary = _fake_run(run, 2, give_up_after=2)  # stops after 2 steps: failed subtasks
    html = (run / PAGE_FILE).read_text()
    causes = {c: n for c, n in summary["failure_causes"]["overall"].items() if n}
    assert causes, "the stand-in gave up, so some subtask failed for a reason"
    assert "Why subtasks failed" in html
    assert f"<dt>protocol</dt><dd>{summary['protocol']}</dd>" in html and "Under each protocol" in html
    for cause, n in causes.items():
        label = cause.replace("_", " ")
        assert f"<td>{label}</td><td>{n}</td>" in html
        assert f"<option>{label}</option>" in html  # the table can be filtered by it


def test_ablation_folder_gets_a_comparison_page_with_deltas_and_maps(tmp_path, monkeypatch):
    from metanav.evaluation.run import harness
    from metanav.evaluation.run.experiments import run_many, write_combined
    from metanav.evaluation.scoring.paired import report_paired

    monkeypatch.setattr(harness, "load_episodes", lambda config: F.make_goat_episodes(2))

    out = tmp_path / "ablate"
    items = [(label, _fake_config("eval.pictures=-1"), out / label) for label in ("metanav", "no-reflection")]
    episodes_factory = F.FakeFactory(detour=(9, 1))
    summaries = run_many(items, factory=episodes_factory)
    rows = list(zip(["full", "without reflection"], summaries))
    write_combined(out, "Ablation (fake room)", rows, "variant")
    assert (out / PAGE_FILE).is_file()  # written with the combined report, before the paired numbers
    report_paired(out, [(label, folder) for (label, _), (_, _, folder) in zip(rows, items)])
    html = (out / PAGE_FILE).read_text()
    assert "Ablation (fake room)" in html and "(reference)" in html
    delta_cells = re.findall(r'<td class="[^"]*">([^<]*)</td>', html.split('id="paired-table"')[1].split("</table>")[0])
    assert any(re.match(r"[+-]\d+\.\d \[", c) for c in delta_cells), delta_cells  # Δ with its CI
    assert 'href="metanav/report.html#subtask=' in html and 'href="no-reflection/report.html#subtask=' in html
    assert html.count('class="side-map"') == 2 * len({r["episode_key"] for r in _records(out / "metanav")})
