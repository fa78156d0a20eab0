"""Memory of a long VectorEnv run over a large scenario pool: resident set
size after a warm-up and at the end (the issue's bound: at most 5 % growth
after warm-up over 60,000 batch steps).

    .venv/bin/python benches/vector_memory.py [--steps 60000] [--warmup 10000] [--seeds 300]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import mdgsim


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=60_000)
    p.add_argument("--warmup", type=int, default=10_000)
    p.add_argument("--seeds", type=int, default=300, help="seeds per built-in family (pool = 3 x seeds)")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--agents", type=int, default=32)
    a = p.parse_args()
    t0 = time.perf_counter()
    venv = mdgsim.VectorEnv(
        scenarios=mdgsim.Builtin(seeds=range(a.seeds)), controlled="vehicles",
        num_envs=a.num_envs, agents_per_env=a.agents, threads=2, horizon=40,
    )
    print(f"pool of {len(venv.scenarios)} scenarios built in {time.perf_counter() - t0:.1f} s, RSS {rss_mb():.1f} MB")
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (venv.num_rows, 2)).astype(np.float32)
    warm = None
    t0 = time.perf_counter()
    for k in range(1, a.steps + 1):
        venv.step(actions)
        if k == a.warmup:
            warm = rss_mb()
            print(f"after warm-up ({k} steps): RSS {warm:.1f} MB")
        elif k % 10_000 == 0:
            print(f"step {k}: RSS {rss_mb():.1f} MB ({time.perf_counter() - t0:.0f} s)")
    end = rss_mb()
    print(f"end ({a.steps} steps): RSS {end:.1f} MB, growth after warm-up {100 * (end - warm) / warm:+.2f} %")


if __name__ == "__main__":
    main()
