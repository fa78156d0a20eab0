"""Throughput of the Python APIs, in agent-steps per second (a benchmark, not a test).

    .venv/bin/python benches/python_env.py [--quick]

- PettingZoo parallel API: 64 controlled agents on a dense built-in highway
  (IDM background for everyone else), random actions, one thread.
- Batched API (``mdgsim.VectorEnv``): 16 dense highways x 64 agents each,
  IDM background, on 1 and 2 threads.
- The PettingZoo API on the WOMD fixture (every valid agent, IDM background)
  when ../shared/data is present.

SUMO (libsumo, IDM, one core, 64 vehicles on a three-lane highway;
``benches/sumo_highway.py``) runs in the same process before and after, and
each figure is also given as a ratio to it; without libsumo
(``pip install '.[bench]'``) the ratios are left out.

Terminations are switched off so that every agent stays live and each
figure is steady-state stepping (resets excluded; truncation at the log's
end restarts the episode). Observations use the default settings (D = 375).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import sys

import numpy as np

import mdgsim

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sumo_highway import sumo_agent_steps_per_s  # noqa: E402

STEADY = dict(terminate_on_collision=False, terminate_on_offroad=False, terminate_on_goal=False)
WOMD = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "womd" / "motion_data_one_scenario.tfrecord"


def cpu() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def pettingzoo(env, seconds: float) -> tuple[float, int]:
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    elapsed_reset = 0.0
    while time.perf_counter() - t0 < seconds:
        if not env.agents:
            r = time.perf_counter()
            env.reset()
            elapsed_reset += time.perf_counter() - r
        # One batch from the "policy" per step, split into per-agent rows.
        batch = rng.uniform(-0.3, 0.3, (len(env.agents), 2)).astype(np.float32)
        actions = dict(zip(env.agents, batch))
        n += len(actions)
        env.step(actions)
    return n / (time.perf_counter() - t0 - elapsed_reset), len(env.possible_agents)


def batched(venv, seconds: float) -> float:
    obs, mask = venv.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (venv.num_rows, 2)).astype(np.float32)
    for _ in range(5):
        venv.step(actions)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += int(mask.sum())
        venv.step(actions)
    return n / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="1 s per figure instead of 5")
    args = p.parse_args()
    seconds = 1.0 if args.quick else 5.0
    print(f"machine: {cpu()}, {os.cpu_count()} cores; mdgsim {mdgsim.__version__}")
    try:
        sumo_before = sumo_agent_steps_per_s(64, seconds)
    except ImportError:
        sumo_before = None
        print("SUMO: libsumo not installed (pip install '.[bench]'): no ratios")
    rows: list[tuple[str, float]] = []

    highway = mdgsim.embedded("highway", 1, density=6.0)
    env = mdgsim.parallel_env(scenarios=[highway], controlled="vehicles", max_agents=64, background="idm", **STEADY)
    rate, agents = pettingzoo(env, seconds)
    rows.append((f"PettingZoo API, built-in highway ({highway.num_tracks} tracks, {agents} controlled, IDM background)", rate))

    if WOMD.exists():
        env = mdgsim.parallel_env(scenarios=str(WOMD), controlled="all_valid", background="idm", **STEADY)
        rate, agents = pettingzoo(env, seconds)
        rows.append((f"PettingZoo API, WOMD fixture (83 tracks, {agents} controlled, IDM background)", rate))

    scenes = [mdgsim.embedded("highway", s, density=6.0) for s in range(8)]
    for threads in (1, 2):
        venv = mdgsim.VectorEnv(scenarios=scenes, controlled="vehicles", num_envs=16, agents_per_env=64,
                                threads=threads, background="idm", **STEADY)
        rate = batched(venv, seconds)
        rows.append((f"batched API, 16 built-in highways x 64 agents, IDM background, {threads} thread(s)", rate))

    sumo = None
    if sumo_before is not None:
        sumo = 0.5 * (sumo_before + sumo_agent_steps_per_s(64, seconds))
        print(f"SUMO (libsumo, IDM, 1 core, 64 vehicles): {sumo:,.0f} agent-steps/s (mean of before and after)")
    for what, rate in rows:
        ratio = f"  {rate / sumo:.2f} x SUMO" if sumo else ""
        print(f"{what}: {rate:,.0f} agent-steps/s{ratio}")


if __name__ == "__main__":
    main()
