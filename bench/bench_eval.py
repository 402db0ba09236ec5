"""Throughput of the evaluation harness (kept short: a few small GOAT episodes).

Prints, for the embedded GOAT benchmark with the offline MetaNav agent:

* wall time per episode and per step, with model calls included and excluded (the offline backend's
  MiniLM calls are the "model" here; with GPT-4o they would add ~5 s each, paper Table 6);
* episodes per minute with 1 and 2 local workers (spawn pool; the 2-worker run is compared with the
  1-worker run measured in the same invocation, and must give identical records);
* the reference: the harness's own overhead per step, measured on a trivial in-memory world with a
  stand-in agent (so the real stack's cost can be read against what the harness itself adds).

``python bench/bench_eval.py [episodes] [max_steps]`` (defaults 4 and 6).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "evaluation"))

from metanav.config import load_config
from metanav.evaluation.run.harness import load_episodes, run_evaluation

VOLATILE = ("wall_s", "model_ms", "latency_ms")


def _records(out: Path) -> list[dict]:
    recs = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    recs = [{k: v for k, v in r.items() if k not in VOLATILE} for r in recs]
    return sorted(recs, key=lambda r: (r["episode_index"], r["subtask_index"]))


def _run(config, episodes, out: Path, factory=None) -> tuple[float, dict]:
    started = time.perf_counter()
    summary = run_evaluation(config, out, episodes=episodes, factory=factory)
    return time.perf_counter() - started, summary


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0], allow_abbrev=False)
    parser.add_argument("episodes", nargs="?", type=int, default=4, help="GOAT episodes of 2 subtasks (default 4)")
    parser.add_argument("max_steps", nargs="?", type=int, default=6, help="steps per subtask (default 6)")
    args = parser.parse_args()
    n, steps = args.episodes, args.max_steps
    base = ["eval.benchmark=goat", f"eval.episodes={n}", "eval.progress=false", "eval.pictures=0", "eval.videos=0",
            f"agent.max_steps={steps}", "sim.goat_min_subtasks=2", "sim.goat_max_subtasks=2"]
    tmp = Path(tempfile.mkdtemp(prefix="bench_eval_"))
    try:
        cfg1 = load_config("fast", "metanav", base)
        episodes = load_episodes(cfg1)
        wall1, s1 = _run(cfg1, episodes, tmp / "w1")
        cfg2 = load_config("fast", "metanav", [*base, "eval.workers=2"])
        wall2, _ = _run(cfg2, episodes, tmp / "w2")
        same = _records(tmp / "w1") == _records(tmp / "w2")

        import evalfakes as F

        fake_cfg = load_config("fast", "metanav", ["eval.progress=false", "eval.pictures=0", "eval.videos=0"])
        fake_eps = F.make_goat_episodes(20)
        wall_f, s_f = _run(fake_cfg, fake_eps, tmp / "fake", factory=F.FakeFactory(detour=(9.0, 1.0)))
        fake_steps = sum(1 for line in (tmp / "fake" / "episodes.jsonl").read_text().splitlines())
        fake_decisions = s_f["timing"]["steps_per_subtask"] * s_f["subtasks"] + s_f["subtasks"]

        t = s1["timing"]
        print(f"embedded GOAT, offline MetaNav, {n} episodes × 2 subtasks, ≤ {steps} steps per subtask (fast preset)")
        print(f"  per episode            : {t['wall_s_per_episode']:.2f} s (inside the worker)")
        print(f"  per step, model incl.  : {t['wall_ms_per_step']:.1f} ms")
        print(f"  per step, model excl.  : {t['wall_ms_per_step_excluding_model']:.1f} ms")
        print(f"  model time per episode : {t['model_s_per_episode']:.2f} s (offline MiniLM scoring / target checks)")
        print(f"  episodes/min, 1 worker : {60.0 * n / wall1:.2f}  (run wall {wall1:.1f} s, setup included)")
        print(f"  episodes/min, 2 workers: {60.0 * n / wall2:.2f}  (run wall {wall2:.1f} s; speed-up {wall1 / wall2:.2f}×)")
        print(f"  2-worker records identical to 1-worker: {same}")
        print(f"reference — harness overhead alone (in-memory world, stand-in agent, {fake_steps} subtasks):")
        print(f"  per step               : {1000.0 * wall_f / max(fake_decisions, 1):.2f} ms "
              f"({100.0 * (wall_f / max(fake_decisions, 1)) / max(t['wall_ms_per_step'] / 1000.0, 1e-9):.1f}% of a real step)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
