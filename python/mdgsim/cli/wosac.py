"""``mdgsim wosac``: the Sim Agents challenge's realism metrics of a
submission, or of rollouts simulated here (:func:`mdgsim.wosac`)."""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from ..sim_agents import CONFIGS, POLICIES, ROLLOUTS, markdown_table, wosac
from ..errors import ConfigError
from .common import HELD_OUT_SEED, bounded, writable_file


def run(args: argparse.Namespace) -> int:
    if (args.submission is None) == (args.policy is None):
        raise ConfigError("wosac: give exactly one of --submission FILE or --policy NAME")
    for path, what in ((args.json, "--json"), (args.write_submission, "--write-submission")):
        if path is not None:
            writable_file(path, what)
    start = time.perf_counter()
    result: dict[str, Any] = wosac(
        args.scenarios,
        submission=args.submission,
        policy=args.policy,
        rollouts=args.rollouts,
        config=args.config,
        first_seed=args.first_seed,
        scenes=args.scenes,
        seed=args.seed,
        workers=args.workers,
        write_submission=args.write_submission,
        json_path=args.json,
        quiet=args.quiet,
    )
    seconds = time.perf_counter() - start
    rows = result["scenarios"]
    if len(rows) > 1 and len(rows) <= 20:
        print("| scenario | meta-metric | kinematic | interactive | map-based | minADE (m) |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            b = r["bucketed"]
            print(f"| {r['scenario_id']} | {b['realism_meta_metric']:.4f} | {b['kinematic_metrics']:.4f} | {b['interactive_metrics']:.4f} | {b['map_based_metrics']:.4f} | {b['min_ade']:.3f} |")
        print()
    print(markdown_table([result]))
    what = "scored" if args.submission else "simulated and scored"
    print(f"\n{len(rows)} scenarios {what} under {result['config']} in {seconds:.1f} s ({len(rows) / seconds:.2f} scenarios/s)")
    if result["valid_sim_agent"] is False:
        print(f"note: {result['policy']} reads the logged future, so it is not a valid sim agent (the challenge allows only the history)")
    if args.json:
        print(f"wrote {args.json}")
    if args.write_submission:
        print(f"wrote {args.write_submission}")
    if args.print_json:
        print(json.dumps(result["metrics"], indent=1))
    return 0


def add_commands(sub: Any) -> None:
    p = sub.add_parser("wosac", help="Waymo Sim Agents realism metrics of a submission, or of rollouts simulated here")
    p.add_argument("scenarios", nargs="+", help="WOMD scenario files or globs (or builtin[:FAMILY,...] with --policy)")
    p.add_argument("--submission", default=None, help="a SimAgentsChallengeSubmission file to score")
    p.add_argument("--policy", default=None, help=f"simulate the rollouts: {', '.join(POLICIES)} (the MDG ones also as NAME:R, replanning every R steps) or a checkpoint file")
    p.add_argument("--rollouts", type=bounded(1, 1024), default=ROLLOUTS, help=f"rollouts per scenario (the challenge's {ROLLOUTS})")
    p.add_argument("--write-submission", default=None, metavar="OUT", help="save the simulated rollouts as a submission file")
    p.add_argument("--config", default="2025", choices=sorted(CONFIGS), help="metrics config (default 2025)")
    p.add_argument("--json", default=None, metavar="OUT", help="write the metrics as JSON")
    p.add_argument("--first-seed", type=bounded(0, 2**63), default=HELD_OUT_SEED, help=f"first built-in seed (default {HELD_OUT_SEED})")
    p.add_argument("--scenes", type=bounded(1, 10**7), default=None, help="scenarios to run (built-in default 30; files: all)")
    p.add_argument("--seed", type=bounded(0, 2**63), default=0, help="seed of MDG's sampling noise")
    p.add_argument("--workers", type=bounded(1, 1024), default=None, help="threads (default: every core)")
    p.add_argument("--print-json", action="store_true", help="also print the aggregate metrics as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
