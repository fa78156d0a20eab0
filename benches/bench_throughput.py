"""Throughput of ``mdgsim.benchmark``: scenario-runs/s and agent-steps/s
per background (the log, constant-velocity and IDM planners for the ego,
so three runs per scene), on 1 and 2 workers, on held-out built-in scenes
(91-step logs, 80 simulated steps each). The time includes generating the
built-in scenes (about 8 ms each, once per scene) and the Python layer.

    .venv/bin/python benches/bench_throughput.py [--scenes 60] [--mdg-scenes 6]
"""

from __future__ import annotations

import argparse
import time

import mdgsim


def measure(background: str, scenes: int, workers: int) -> tuple[float, float, float]:
    planners = ["log", "constant_velocity", "idm"]
    mdgsim.benchmark(planners=planners, backgrounds=[background], scenes=min(scenes, 3), workers=workers)  # warm-up
    start = time.perf_counter()
    rows = mdgsim.benchmark(planners=planners, backgrounds=[background], scenes=scenes, workers=workers, per_scenario=True)
    seconds = time.perf_counter() - start
    rows = rows.to_dict("records") if hasattr(rows, "to_dict") else rows
    steps = sum(r["agent_steps"] for r in rows)
    agents = steps / len(rows) / 80
    return len(rows) / seconds, steps / seconds, agents


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--scenes", type=int, default=60)
    p.add_argument("--mdg-scenes", type=int, default=6)
    args = p.parse_args()
    print("| background | workers | scenario-runs/s | agent-steps/s | agents per scene |")
    print("|---|---:|---:|---:|---:|")
    for background in ("log", "idm", "mdg"):
        n = args.mdg_scenes if background == "mdg" else args.scenes
        for workers in (1, 2):
            runs, steps, agents = measure(background, n, workers)
            print(f"| {background} | {workers} | {runs:.1f} | {steps:,.0f} | {agents:.1f} |")


if __name__ == "__main__":
    main()
