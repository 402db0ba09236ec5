"""Loader speed on the real benchmark sample, against reading the same files' JSON (the floor).

Prints ms per file for gzip+json alone and for the full parse into Episodes (validation, goal sets,
quaternion conversion), for GOAT-Bench content files and the A-EQA question list. A full GOAT-Bench
val_unseen split is 36 such files: multiply to see what ``metanav dataset-info`` costs there.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from metanav.benchmarks.aeqa import load_aeqa
from metanav.benchmarks.common import read_json
from metanav.benchmarks.goat import load_goat, parse_goat_content

SAMPLE = Path(os.environ.get("METANAV_SHARED_BENCHMARKS", Path(__file__).resolve().parents[2] / "shared" / "benchmarks"))


def _best_ms(fn, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, (time.perf_counter() - t) * 1000.0)
    return best


def main() -> None:
    if not SAMPLE.is_dir():
        print(f"benchmark sample not found at {SAMPLE}; nothing to measure")
        return
    files = sorted((SAMPLE / "goat_bench" / "val_unseen" / "content").glob("*.json.gz"))
    read = _best_ms(lambda: [read_json(f) for f in files])
    datas = [read_json(f) for f in files]
    parse = _best_ms(lambda: [parse_goat_content(d, str(f)) for d, f in zip(datas, files)])
    full = _best_ms(lambda: load_goat(files[0].parent))
    n_eps = len(load_goat(files[0].parent))
    print(f"GOAT-Bench sample: {len(files)} content files, {n_eps} episodes")
    print(f"  gzip+json only (reference): {read / len(files):7.2f} ms/file")
    print(f"  parse into Episodes:        {parse / len(files):7.2f} ms/file")
    print(f"  load_goat (read + parse):   {full / len(files):7.2f} ms/file  -> ~{full / len(files) * 36 / 1000:.2f} s for 36 scenes")
    aeqa = SAMPLE / "aeqa" / "aeqa_questions-184.json"
    read_q = _best_ms(lambda: read_json(aeqa))
    load_q = _best_ms(lambda: load_aeqa(aeqa))
    print(f"A-EQA (184 questions): json only {read_q:.2f} ms, load_aeqa {load_q:.2f} ms")


if __name__ == "__main__":
    main()
