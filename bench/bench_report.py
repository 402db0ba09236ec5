"""Size and write time of the run page (``report.html``) for 10 and 100 episodes, beside report.md.

The records are real: one GOAT episode of the embedded benchmark run by the offline MetaNav agent
(or the episodes of ``--run DIR``), repeated under new episode keys up to 10 and 100 episodes, so the
page carries the decision logs of real subtasks. Reference measured in the same run: writing
``report.md`` (and ``summary.json``) from the same records. The per-step frames of an episode with a
video lie beside the page; their size is printed for the real episode.

    .venv/bin/python bench/bench_report.py [--run DIR] [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
import time
from pathlib import Path

from metanav.evaluation.records import SubtaskRecord
from metanav.evaluation.run import rundir
from metanav.evaluation.scoring.report import render_report
from metanav.viz.html import PAGE_FILE, write_run_page
from metanav.viz.html.run_page import read_records


def _real_run(folder: Path) -> Path:
    from metanav.cli import main

    code = main(["eval", "--episodes", "1", "--out", str(folder), "--no-progress", "eval.videos=1", "eval.pictures=1"])
    if code != 0:
        raise SystemExit(f"the real episode did not run (exit {code})")
    return folder


def _scaled(records: list[SubtaskRecord], episodes: int) -> list[SubtaskRecord]:
    """``episodes`` episodes made of the real ones, each copy under its own key and index."""
    groups: dict[str, list[SubtaskRecord]] = {}
    for r in records:
        groups.setdefault(r.episode_key, []).append(r)
    base = list(groups.values())
    out = []
    for i in range(episodes):
        for r in base[i % len(base)]:
            out.append(dataclasses.replace(r, episode_key=f"{r.episode_key}~{i}", episode_index=i,
                                           episode_id=f"{r.episode_id}~{i}"))
    return out


def _timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--run", default=None, help="a finished run folder to take the records from")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        run = Path(args.run) if args.run else _real_run(Path(tmp) / "real")
        records, problems = read_records(run / rundir.EPISODES_FILE)
        summary = json.loads((run / rundir.SUMMARY_FILE).read_text(encoding="utf-8"))
        frames = [p for p in (run / rundir.PICTURES_DIR).glob("*_frames/*.jpg")]
        subtasks = len(records)
        steps = sum(r.steps for r in records)
        print(f"records: {len({r.episode_key for r in records})} real episode(s), {subtasks} subtasks, {steps} steps"
              + (f" ({len(problems)} unreadable lines skipped)" if problems else ""))
        if frames:
            size = sum(p.stat().st_size for p in frames)
            print(f"per-step frames of one video episode: {len(frames)} JPEGs, {size / 1e6:.2f} MB beside the page")
        print(f"{'episodes':>8} {'subtasks':>8} {'report.html':>12} {'write':>9} {'report.md':>10} {'write (ref)':>11}")
        for n in (10, 100):
            recs = _scaled(records, n)
            out = Path(tmp) / f"scaled-{n}"
            (out / rundir.PICTURES_DIR).mkdir(parents=True)
            md_path = out / rundir.REPORT_FILE
            page_s = _timed(lambda out=out, recs=recs: write_run_page(out, summary, recs), args.repeats)
            md_s = _timed(lambda md_path=md_path, recs=recs: md_path.write_text(render_report(summary, (), recs),
                                                                                encoding="utf-8"), args.repeats)
            html_mb = (out / PAGE_FILE).stat().st_size / 1e6
            md_kb = md_path.stat().st_size / 1e3
            print(f"{n:>8} {len(recs):>8} {html_mb:>9.2f} MB {1000 * page_s:>6.0f} ms {md_kb:>7.0f} kB {1000 * md_s:>8.0f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
