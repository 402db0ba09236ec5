"""Per-decision planning cost of D2: U + p_ep vectorised vs the literal double loop (paper Table 6,
"Unified Scoring & Penalty" = 2.0 ms).

Prints, for frontier counts and footprint histories typical of a 50-step subtask and of a whole
multi-subtask GOAT episode, the median time of the vectorised numpy version and of the reference
loop measured in the same run, and checks that they agree.

    .venv/bin/python bench/bench_agent.py
"""

from __future__ import annotations

import time

import numpy as np

from metanav.planning.utility import (
    episodic_penalty,
    episodic_penalty_loop,
    euclidean_distances,
    minmax_normalize,
    utility,
)


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return float(np.median(times))


def _score(frontiers: np.ndarray, visited: np.ndarray, steps: np.ndarray, t: int, s_sem: np.ndarray, pos: np.ndarray,
           penalty) -> np.ndarray:
    c = minmax_normalize(euclidean_distances(pos, frontiers))
    p = penalty(frontiers, visited, steps, t, 0.95, 1.0)
    return utility(s_sem, c, p, 1.0, 0.3, 0.5)


def main() -> None:
    rng = np.random.default_rng(0)
    print(f"{'frontiers':>9} {'footprints':>10} {'vectorised ms':>14} {'loop ms':>9} {'speed-up':>9}")
    for n_f, n_p in [(8, 50), (20, 50), (20, 300), (40, 500)]:
        frontiers = rng.uniform(-10, 10, size=(n_f, 3))
        visited = rng.uniform(-10, 10, size=(n_p, 3))
        steps = np.arange(n_p)
        s_sem = rng.uniform(0, 1, size=n_f)
        pos = np.zeros(3)
        fast = _score(frontiers, visited, steps, n_p, s_sem, pos, episodic_penalty)
        slow = _score(frontiers, visited, steps, n_p, s_sem, pos, episodic_penalty_loop)
        if not np.allclose(fast, slow, rtol=1e-10, atol=1e-12):
            raise SystemExit("vectorised and loop U disagree")
        args = (frontiers, visited, steps, n_p, s_sem, pos)
        vec = _median_ms(lambda a=args: _score(*a, episodic_penalty), 50)
        loop = _median_ms(lambda a=args: _score(*a, episodic_penalty_loop), 5)
        print(f"{n_f:>9} {n_p:>10} {vec:>14.3f} {loop:>9.2f} {loop / vec:>8.0f}x")


if __name__ == "__main__":
    main()
