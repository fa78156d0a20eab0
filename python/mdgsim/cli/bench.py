"""``mdgsim bench``: planners against log, IDM and MDG traffic, scored by
nuPlan's closed-loop rules (:func:`mdgsim.benchmark`)."""

from __future__ import annotations

import argparse
import time
from typing import Any

from ..bench import BACKGROUNDS, DEFAULT_SCENES, HELD_OUT_SEED, PLANNERS, benchmark, markdown_table
from ..errors import ConfigError
from .common import bounded


def _names(text: str) -> list[str]:
    out = [t for t in text.split(",") if t]
    if not out:
        raise ConfigError(f"expected comma-separated names, got {text!r}")
    return out


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    result = benchmark(
        planners=_names(args.planners),
        backgrounds=_names(args.backgrounds),
        scenarios=args.scenarios,
        first_seed=args.first_seed,
        scenes=args.scenes,
        horizon_s=args.horizon_s,
        workers=args.workers,
        ray=(True if args.ray == "" else args.ray) if args.ray is not None else None,
        seed=args.seed,
        ego=_names(args.ego),
        out=args.out,
        resume=args.resume,
        quiet=args.quiet,
        wosac=args.wosac if args.wosac is not None else False,
    )
    rows: list[dict[str, Any]] = result.to_dict("records") if hasattr(result, "to_dict") else result
    print(markdown_table(rows))
    seconds = time.perf_counter() - start
    runs = sum(r["scenarios"] for r in rows)
    steps = sum(r["agent_steps"] for r in rows)
    print(f"\n{runs} scenario-runs in {seconds:.1f} s ({runs / seconds:.1f} scenario-runs/s, {steps / seconds:,.0f} agent-steps/s)")
    for r in rows:
        print(f"  {r['planner']} vs {r['background']}: background collisions {100 * r['background_collision_rate']:.2f} %, off-road {100 * r['background_offroad_rate']:.2f} % of vehicle agent-steps")
    if args.wosac is not None:
        print("\nThe backgrounds as Sim Agents (WOSAC 2025 realism, 32 rollouts of every sim agent):\n")
        print("| background | policy | valid sim agent | scenarios | meta-metric | kinematic | interactive | map-based | minADE (m) |")
        print("|---|---|---|---|---|---|---|---|---|")
        seen = set()
        for r in rows:
            if r["background"] in seen:
                continue
            seen.add(r["background"])
            valid = "yes" if r["wosac_valid_sim_agent"] else "**no** (reads the logged future)"
            print(f"| {r['background']} | {r['wosac_policy']} | {valid} | {r['wosac_scenarios']} | {r['wosac_realism_meta_metric']:.4f} "
                  f"| {r['wosac_kinematic_metrics']:.4f} | {r['wosac_interactive_metrics']:.4f} | {r['wosac_map_based_metrics']:.4f} | {r['wosac_min_ade']:.3f} |")
    if args.out:
        print(f"wrote {args.out}/results.json, scenarios.csv, cls.png, components.png, cls_hist.png")
    return 0


def add_commands(sub: Any) -> None:
    p = sub.add_parser("bench", help="benchmark planners against log (non-reactive), IDM and MDG (reactive) traffic by nuPlan's CLS")
    p.add_argument("--planners", default=",".join(PLANNERS), help=f"comma-separated: {', '.join(PLANNERS)} or checkpoint files (default: all)")
    p.add_argument("--backgrounds", default=",".join(BACKGROUNDS), help=f"comma-separated: {', '.join(BACKGROUNDS)} or mdg:R (MDG replanning every R steps, e.g. mdg:40 at 0.25 Hz; default: all three)")
    p.add_argument("--scenarios", nargs="+", default=["builtin"], help="builtin[:FAMILY,...] or WOMD / GPUDrive files or globs (default: builtin)")
    p.add_argument("--first-seed", type=bounded(0, 2**63), default=HELD_OUT_SEED, help=f"first built-in seed (default {HELD_OUT_SEED}, held out from training)")
    p.add_argument("--scenes", type=bounded(1, 10**7), default=None, help=f"scenarios to run (built-in default {DEFAULT_SCENES}; files: all)")
    p.add_argument("--horizon-s", type=float, default=None, help="seconds to simulate (default: the log's)")
    p.add_argument("--workers", type=bounded(1, 1024), default=None, help="threads (default: every core)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS", help="shard over a Ray cluster (default address: a local one)")
    p.add_argument("--seed", type=bounded(0, 2**63), default=0, help="seed of MDG's sampling noise")
    p.add_argument("--ego", default="sdc", help="comma-separated selectors of the scored egos (default: sdc)")
    p.add_argument("--out", default=None, help="folder for results.json, scenarios.csv and the plots")
    p.add_argument("--resume", action="store_true", help="continue the interrupted run in --out")
    p.add_argument("--wosac", type=bounded(1, 10**7), default=None, metavar="N", help="also score the backgrounds as Sim Agents (WOSAC 2025) on the first N scenarios")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
