"""The evaluations of a checkpoint: ``eval-openloop`` (CR, OR, SADE,
minSADE), ``eval-guidance`` (controllable generation) and
``eval-closedloop`` (every vehicle driven in the simulator). They share
their arguments through :func:`common.evaluation_parent`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from .. import _core
from ..errors import ConfigError
from ..selectors import LIMITS
from .common import bounded, checkpoint, data, evaluation_parent, scene_progress, schedules, writable_file


def _start(args: argparse.Namespace, densities: bool) -> tuple[Path, dict[str, Any]]:
    """Checks what an evaluation writes and reads before it runs."""
    path = checkpoint(args.checkpoint)
    if args.json:
        writable_file(args.json, "--json")
    source = data(args.data, args.first_seed, args.densities if densities else None)
    return path, source


def _finish(args: argparse.Namespace, rows: Any) -> None:
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")


def openloop_tables(scores: list[dict[str, Any]]) -> str:
    """The open-loop table, then its breakdown by agent class, as Markdown."""
    lines = ["| method | CR (%) | OR (%) | SADE (m) | minSADE (m) | samples | scenes | s / scene |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for s in scores:
        lines.append(
            f"| {s['method']} | {100 * s['collision_rate']:.2f} | {100 * s['offroad_rate']:.2f} | "
            f"{s['sade']:.3f} | {s['min_sade']:.3f} | {s['samples']} | {s['scenes']} | {s['seconds_per_scene']:.3f} |"
        )
    if not scores:
        return "\n".join(lines)
    # Where the errors are: the SDC, turning agents, agents far from the SDC.
    classes = [c["class"] for c in scores[0]["classes"]]
    names = {"sdc": "SDC", "turning": "turning", "far": "far (> 80 m)", "other": "other"}
    head = " | ".join(f"{names[c]} ADE (m) | {names[c]} OR (%)" for c in classes)
    lines += [f"\n| method | {head} |", "|---|" + "---:|" * (2 * len(classes))]
    for s in scores:
        cells = " | ".join(f"{c['ade']:.3f} | {100 * c['offroad_rate']:.2f}" for c in s["classes"])
        lines.append(f"| {s['method']} | {cells} |")
    counts = ", ".join(f"{names[c['class']]} {c['agents']}" for c in scores[0]["classes"])
    lines.append(f"\nagents per class: {counts}")
    return "\n".join(lines)


def run_openloop(args: argparse.Namespace) -> int:
    path, source = _start(args, densities=False)
    on_scene, close = scene_progress(args)
    try:
        scores = json.loads(
            _core.eval_openloop(
                str(path), on_scene, schedules(args.schedules), scenes=args.scenes, first=0,
                samples=args.samples, seed=args.seed, baselines=not args.no_baselines, **source,
            )
        )
    finally:
        close()
    print(openloop_tables(scores))
    _finish(args, scores)
    return 0


def steps_list(text: str) -> list[int]:
    """``1,5,10`` as denoising steps."""
    top = int(LIMITS["schedule_steps"])
    try:
        out = [int(v) for v in text.split(",") if v]
    except ValueError:
        raise ConfigError(f"--steps expects comma-separated integers, got {text!r}") from None
    if not out or any(v < 1 or v > top for v in out):
        raise ConfigError(f"--steps expects integers in [1, {top}], got {text!r}")
    return out


def run_guidance(args: argparse.Namespace) -> int:
    path, source = _start(args, densities=False)
    source.pop("densities", None)
    if not 0.0 < args.alpha <= 1.0:
        raise ConfigError(f"--alpha must be in (0, 1], got {args.alpha}")
    steps = steps_list(args.steps)
    on_scene, close = scene_progress(args)
    try:
        rows = json.loads(
            _core.eval_guidance(
                str(path), on_scene, steps, scenes=args.scenes, first=0, seeds=args.samples,
                seed=args.seed, alpha=args.alpha, **source,
            )
        )
    finally:
        close()
    print("| method | CR (%) | GR (%) | SADE (m) | ms / scene |")
    print("|---|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['method']} | {100 * r['collision_rate']:.2f} ± {100 * r['collision_rate_std']:.2f} "
            f"| {100 * r['goal_reach_rate']:.2f} ± {100 * r['goal_reach_rate_std']:.2f} "
            f"| {r['sade']:.3f} ± {r['sade_std']:.3f} | {r['ms_per_scene']:.1f} |"
        )
    print(f"{rows[0]['scenes']} scenes, {rows[0]['targets']} targets, {args.samples} seeds")
    _finish(args, rows)
    return 0


def run_closedloop(args: argparse.Namespace) -> int:
    path, source = _start(args, densities=True)
    if "," in args.schedule:
        raise ConfigError(f"--schedule takes one schedule, got {args.schedule!r}")
    ((_, schedule, steps),) = schedules(args.schedule)
    on_scene, close = scene_progress(args)
    try:
        rows = json.loads(
            _core.eval_closedloop(
                str(path), on_scene, scenes=args.scenes, first=0, replan_every=args.replan_every,
                horizon=args.horizon, schedule=schedule, steps=steps, **source,
            )
        )
    finally:
        close()
    print("| method | collision (%) | at fault (%) | off-road (%) | log displacement (m) | plan consistency (m) "
          "| agent-steps/s | vehicles / scene |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        pc = r["plan_consistency_m"]
        pc_text = "-" if pc is None or pc != pc else f"{pc:.3f}"
        print(
            f"| {r['method']} | {100 * r['collision_rate']:.2f} | {100 * r['at_fault_collision_rate']:.2f} "
            f"| {100 * r['offroad_rate']:.2f} "
            f"| {r['log_displacement_m']:.2f} | {pc_text} | {r['agent_steps_per_s']:.0f} | {r['agents_per_scene']:.1f} |"
        )
    _finish(args, rows)
    return 0


def add_commands(sub: Any) -> None:
    """Registers ``eval-openloop``, ``eval-guidance`` and ``eval-closedloop``."""
    seed = argparse.ArgumentParser(add_help=False)
    seed.add_argument("--seed", type=bounded(0, 2**63), default=0, help="seed of the samples")
    ev = sub.add_parser(
        "eval-openloop", parents=[evaluation_parent(100), seed],
        help="score a checkpoint open loop: CR, OR, SADE, minSADE against constant velocity and IDM",
    )
    ev.add_argument("--samples", type=bounded(1, int(LIMITS["samples"])), default=6,
                    help="samples per scene of each MDG schedule")
    ev.add_argument("--schedules", default="one_step,time:5,agents:5", help="comma-separated: one_step, time:L, agents:L")
    ev.add_argument("--no-baselines", action="store_true", help="skip constant velocity, IDM and the log")
    ev.set_defaults(func=run_openloop)
    eg = sub.add_parser(
        "eval-guidance", parents=[evaluation_parent(100), seed],
        help="score goal guidance (the paper's controllable generation): CR, GR, SADE and runtime",
        description="The target agents (objects of interest; tracks to predict on files; else up to 8 vehicles "
        "nearest the SDC) get their logged final positions as goals; all other agents are generated.",
    )
    eg.add_argument("--samples", type=bounded(1, 64), default=3, help="seeds per scene (the spread is over them)")
    eg.add_argument("--steps", default="1,5,10", help="guided denoising steps along agents, comma-separated")
    eg.add_argument("--alpha", type=float, default=0.8, help="guidance alpha in (0, 1] (default 0.8)")
    eg.set_defaults(func=run_guidance)
    ec = sub.add_parser(
        "eval-closedloop", parents=[evaluation_parent(50)],
        help="run every vehicle closed loop with MDG (with and without reuse), IDM and the log: "
        "collision and off-road per agent-step, plan consistency, speed",
    )
    ec.add_argument("--densities", default=None, metavar="D,D,...", help="built-in traffic densities (default 1)")
    ec.add_argument("--replan-every", type=bounded(1, 1000), default=10, help="steps between MDG's plans (default 10: 1 Hz)")
    ec.add_argument("--horizon", type=bounded(1, int(LIMITS["horizon"])), default=None,
                    help="steps per scene (default: to the end of the log)")
    ec.add_argument("--schedule", default="one_step", help="MDG's schedule: one_step, time:L or agents:L")
    ec.set_defaults(func=run_closedloop)
