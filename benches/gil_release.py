"""The GIL is released while Rust steps and observes: two envs stepped from
two threads against the same two envs stepped one after the other (a
benchmark, not a test: the ratio depends on the machine and its load).

    .venv/bin/python benches/gil_release.py [--steps 40] [--repeats 5]

Large observations (32 agents, 128 map pieces within 80 m, every valid agent
of the scene controlled) make the Rust share of a step about 1 ms, so that
the figure is not swamped by thread hand-off latency (tens of microseconds
per hand-off on a VM). Uses the WOMD fixture in ../shared/data when present,
else a dense built-in highway. A ratio near 0.5 is perfect overlap on two
cores; 1.0 would mean the GIL is held while Rust runs.
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from pathlib import Path

import numpy as np

import mdgsim

WOMD = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "womd" / "motion_data_one_scenario.tfrecord"


def make(scenarios: object) -> mdgsim.MdgsimParallelEnv:
    env = mdgsim.parallel_env(
        scenarios=scenarios,
        controlled="all_valid",
        background="idm",
        terminate_on_collision=False,
        terminate_on_offroad=False,
        terminate_on_goal=False,
        obs_agents=32,
        obs_map_chunks=128,
        obs_map_radius_m=80.0,
    )
    env.reset(seed=0)
    return env


def work(env: mdgsim.MdgsimParallelEnv, steps: int) -> None:
    for _ in range(steps):
        if not env.agents:
            env.reset(seed=0)
        env.step({a: np.full(2, 0.05, np.float32) for a in env.agents})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    scenarios: object = str(WOMD) if WOMD.exists() else mdgsim.Builtin(("highway",), range(1))
    envs = [make(scenarios), make(scenarios)]
    agents = len(envs[0].agents)
    ratios = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        work(envs[0], args.steps)
        work(envs[1], args.steps)
        sequential = time.perf_counter() - t
        threads = [threading.Thread(target=work, args=(e, args.steps)) for e in envs]
        t = time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        threaded = time.perf_counter() - t
        ratios.append(threaded / sequential)
        print(f"sequential {sequential * 1e3:7.1f} ms, two threads {threaded * 1e3:7.1f} ms, ratio {ratios[-1]:.2f}")
    print(
        f"{'WOMD fixture' if WOMD.exists() else 'built-in highway'}, {agents} agents per env, "
        f"{os.cpu_count()} cores: best threaded / sequential ratio {min(ratios):.2f}"
    )


if __name__ == "__main__":
    main()
