"""The ``mdgsim`` command line."""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import _core
from .errors import ConfigError, MdgsimError
from .loading import FAMILIES, FORMATS, embedded, load_scenario
from .selectors import LIMITS, NAMES


def _bounded(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: an int in ``[lo, hi]`` (anything else is a usage error, not a traceback)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is outside [{lo}, {hi}]")
        return v

    parse.__name__ = "int"
    return parse


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{v} must be a positive finite number")
    return v


def _writable_file(path: str | Path, what: str) -> Path:
    """``path`` if a file can be written there (checked before any long work)."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{what} {p} is a directory, expected a file path")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"{what} {p}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ConfigError(f"{what} {p} cannot be written (permission denied)")
    return p


def _writable_dir(path: str | Path, what: str) -> Path:
    """``path`` as a directory that exists (made here) and can be written."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{what} {p} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{what} {p} cannot be created: {e.strerror}") from None
    if not os.access(p, os.W_OK):
        raise ConfigError(f"{what} {p} cannot be written (permission denied)")
    return p


def _human(summary: dict[str, Any], path: str, index: int) -> str:
    tt = summary["track_types"]
    mt = summary["map_feature_types"]
    sdc = summary["sdc_track_index"]
    lines = [
        f"{path} [{index}]: scenario {summary['scenario_id']}",
        f"  timesteps        {summary['num_timesteps']} (current index {summary['current_time_index']})",
        f"  tracks           {summary['num_tracks']}: "
        + ", ".join(f"{tt[k]} {k}" for k in ("vehicle", "pedestrian", "cyclist", "other")),
        f"  valid states     {summary['valid_states']}"
        + (f" ({summary['unknown_sizes']} of unknown size: default box per type)" if summary["unknown_sizes"] else ""),
        f"  SDC track        {'unknown' if sdc is None else sdc}",
        f"  to predict       {summary['tracks_to_predict']}",
        f"  map features     {summary['num_map_features']}: "
        + ", ".join(f"{v} {k}" for k, v in mt.items()),
        f"  polyline points  {summary['map_polyline_points']}",
        f"  signal steps     {summary['dynamic_map_states_steps']} "
        f"({summary['signal_lane_states']} lane states)",
        f"  lane graph       {summary['lane_connectivity'].replace('_', ' ')}",
    ]
    return "\n".join(lines)


def _inspect(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.path, index=args.index, format=args.format)
    summary = scenario.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(_human(summary, args.path, args.index))
    return 0


def _scenario(spec: str, index: int, format: str | None) -> Any:
    """A file path, or ``builtin:FAMILY[:SEED]``."""
    if spec.startswith("builtin:"):
        parts = spec.split(":")
        if len(parts) not in (2, 3) or parts[1] not in FAMILIES:
            raise ConfigError(f"built-in scenario {spec!r}: expected builtin:FAMILY[:SEED], FAMILY in {', '.join(FAMILIES)}")
        try:
            seed = int(parts[2]) if len(parts) == 3 else 0
        except ValueError:
            raise ConfigError(f"built-in scenario {spec!r}: the seed must be an int") from None
        return embedded(parts[1], seed)
    return load_scenario(spec, index=index, format=format)


def _checkpoint(spec: str) -> Path:
    from .policy import MDGPolicy

    path = MDGPolicy.pretrained().path if spec == "pretrained" else Path(spec)
    if not path.exists():
        raise ConfigError(f"no checkpoint at {path}")
    return path


def _progress(args: argparse.Namespace) -> Any:
    def on_scene(k: int) -> None:
        if not args.quiet:
            print(f"\r{_bar(k, args.scenes)} scene {k}/{args.scenes}", end="", file=sys.stderr, flush=True)

    return on_scene


def _render(args: argparse.Namespace) -> int:
    _writable_file(args.out, "--out")
    scenario = _scenario(args.scenario, args.index, args.format)
    traffic = None
    if args.background == "mdg":
        from .policy import MDGPolicy, MDGTraffic

        traffic = MDGTraffic(MDGPolicy.load(_checkpoint(args.checkpoint)), replan_every=args.replan_every)._core
    frames = _core.render_rollout(
        scenario,
        args.out,
        sdc=args.sdc,
        background="policy" if args.background == "mdg" else args.background,
        traffic=traffic,
        width=args.width,
        height=args.height,
        view=args.view,
        radius_m=args.radius,
        horizon=args.horizon,
        fps=args.fps,
    )
    print(f"wrote {args.out}: {frames} frames of {args.width}x{args.height}")
    return 0


def _densities(text: str) -> list[float]:
    """``0.5,1,2`` as traffic densities in (0, LIMITS["density"]]."""
    try:
        out = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--densities expects comma-separated numbers, got {text!r}") from None
    top = LIMITS["density"]
    bad = [d for d in out if not (math.isfinite(d) and 0 < d <= top)]
    if bad or not out:
        raise ConfigError(f"--densities must be numbers in (0, {top:g}], got {text!r}")
    return out


def _data(specs: Sequence[str], first_seed: int, densities: str | None = None) -> dict[str, Any]:
    """``builtin[:FAMILY,...]`` or scenario files / globs, as keyword arguments of the core."""
    if len(specs) == 1 and specs[0].split(":")[0] == "builtin":
        parts = specs[0].split(":", 1)
        families = [f for f in parts[1].split(",") if f] if len(parts) == 2 else []
        for f in families:
            if f not in FAMILIES:
                raise ConfigError(f"unknown built-in family {f!r}: expected {', '.join(FAMILIES)}")
        return {
            "data": "builtin",
            "families": families,
            "first_seed": first_seed,
            "densities": _densities(densities) if densities else [],
        }
    if densities:
        raise ConfigError("--densities applies to built-in data only")
    paths: list[str] = []
    for spec in specs:
        hits = sorted(glob.glob(spec)) if any(c in spec for c in "*?[") else [spec]
        if not hits:
            raise ConfigError(f"no scenario file matches {spec!r}")
        paths.extend(hits)
    return {"data": "files", "paths": paths}


def _bar(done: int, total: int, width: int = 24) -> str:
    filled = int(width * done / max(total, 1))
    return "[" + "#" * filled + "." * (width - filled) + "]"


def _clock(seconds: float) -> str:
    s = int(max(seconds, 0))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _overrides(pairs: Sequence[str]) -> str | None:
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set expects KEY=VALUE, got {pair!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            raise ConfigError(f"--set {key}: {value!r} is not a JSON value") from None
    return json.dumps(out) if out else None


def _ema_decay(text: str) -> float:
    """An EMA decay in [0, 1) (0: no average)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}") from None
    if not 0.0 <= v < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}")
    return v


def _train(args: argparse.Namespace) -> int:
    out = _writable_dir(args.out, "--out")
    resume = None
    if args.resume is not None:
        resume = Path(args.resume) if args.resume != "last" else out / "model.safetensors"
        if not resume.exists():
            raise ConfigError(f"--resume: no checkpoint at {resume}")
    data = _data(args.data, args.first_seed, args.densities)
    command = "mdgsim " + " ".join(shlex.quote(a) for a in (args.argv or []))
    notes = f"trained with: {command}"
    last = [0.0]

    def on_step(p: dict[str, Any]) -> bool:
        now = time.monotonic()
        if args.quiet or (now - last[0] < 0.5 and p["step"] != p["steps"]):
            return True
        last[0] = now
        rate = p["samples_per_s"]
        left = (p["steps"] - p["step"]) * args.batch_size / rate if rate > 0 else 0.0
        line = (
            f"\r{_bar(p['step'], p['steps'])} step {p['step']}/{p['steps']}  loss {p['total']:.4g} "
            f"(L_d {p['denoise']:.4g}, L_p {p['predict']:.4g})  {rate:.2f} scenes/s  "
            f"{_clock(p['elapsed_s'])} elapsed, {_clock(left)} left "
        )
        print(line, end="", file=sys.stderr, flush=True)
        return True

    summary = _core.train(
        str(out),
        on_step,
        preset_name=args.preset,
        steps=args.steps,
        batch_size=args.batch_size,
        seed=args.seed,
        checkpoint_every=args.checkpoint_every,
        resume=None if resume is None else str(resume),
        max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes,
        notes=notes,
        overrides_json=_overrides(args.set),
        eval_every=args.eval_every,
        eval_scenes=args.eval_scenes,
        eval_samples=args.eval_samples,
        ema_decay=args.ema,
        **data,
    )
    if not args.quiet:
        print(file=sys.stderr)
    state = "stopped early" if summary["stopped_early"] else "done"
    print(
        f"{state} at step {summary['step']}: mean loss of the last 50 steps {summary['final_loss']:.4g}; "
        f"checkpoint {summary['checkpoint']}, losses {out / 'losses.csv'}, curve {out / 'loss.png'}"
    )
    return 0


def _schedules(spec: str) -> list[tuple[str, str, int]]:
    """``one_step,time:5,agents:5`` as (label, schedule, steps)."""
    out = []
    for item in spec.split(","):
        name, _, steps = item.partition(":")
        if name not in NAMES["closed_loop_schedules"]:
            raise ConfigError(f"unknown schedule {name!r} in {spec!r}: expected one_step, time:L or agents:L")
        try:
            n = 1 if name == "one_step" else int(steps)
        except ValueError:
            raise ConfigError(f"schedule {item!r}: expected {name}:L with an integer L") from None
        label = "MDG 1-step" if name == "one_step" else f"MDG {name} {n}-step"
        out.append((label, name, n))
    return out


def _eval_openloop(args: argparse.Namespace) -> int:
    checkpoint = _checkpoint(args.checkpoint)
    if args.json:
        _writable_file(args.json, "--json")
    data = _data(args.data, args.first_seed)
    scores = json.loads(
        _core.eval_openloop(
            str(checkpoint),
            _progress(args),
            _schedules(args.schedules),
            scenes=args.scenes,
            first=0,
            samples=args.samples,
            seed=args.seed,
            baselines=not args.no_baselines,
            **data,
        )
    )
    if not args.quiet:
        print(file=sys.stderr)
    table = ["| method | CR (%) | OR (%) | SADE (m) | minSADE (m) | samples | scenes | s / scene |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for s in scores:
        table.append(
            f"| {s['method']} | {100 * s['collision_rate']:.2f} | {100 * s['offroad_rate']:.2f} | "
            f"{s['sade']:.3f} | {s['min_sade']:.3f} | {s['samples']} | {s['scenes']} | {s['seconds_per_scene']:.3f} |"
        )
    print("\n".join(table))
    # Where the errors are: the SDC, turning agents, agents far from the SDC.
    classes = [c["class"] for c in scores[0]["classes"]] if scores else []
    names = {"sdc": "SDC", "turning": "turning", "far": "far (> 80 m)", "other": "other"}
    head = " | ".join(f"{names[c]} ADE (m) | {names[c]} OR (%)" for c in classes)
    per_class = [f"\n| method | {head} |", "|---|" + "---:|" * (2 * len(classes))]
    for s in scores:
        cells = " | ".join(f"{c['ade']:.3f} | {100 * c['offroad_rate']:.2f}" for c in s["classes"])
        per_class.append(f"| {s['method']} | {cells} |")
    if scores:
        counts = ", ".join(f"{names[c['class']]} {c['agents']}" for c in scores[0]["classes"])
        per_class.append(f"\nagents per class: {counts}")
        print("\n".join(per_class))
    if args.json:
        Path(args.json).write_text(json.dumps(scores, indent=2) + "\n")
    return 0


def _steps_list(text: str) -> list[int]:
    try:
        out = [int(v) for v in text.split(",") if v]
    except ValueError:
        raise ConfigError(f"--steps expects comma-separated integers, got {text!r}") from None
    if not out or any(v < 1 or v > 1000 for v in out):
        raise ConfigError(f"--steps expects integers in [1, 1000], got {text!r}")
    return out


def _eval_guidance(args: argparse.Namespace) -> int:
    checkpoint = _checkpoint(args.checkpoint)
    if args.json:
        _writable_file(args.json, "--json")
    data = _data(args.data, args.first_seed)
    data.pop("densities", None)
    if not 0.0 < args.alpha <= 1.0:
        raise ConfigError(f"--alpha must be in (0, 1], got {args.alpha}")
    rows = json.loads(
        _core.eval_guidance(
            str(checkpoint),
            _progress(args),
            _steps_list(args.steps),
            scenes=args.scenes,
            first=0,
            seeds=args.samples,
            seed=args.seed,
            alpha=args.alpha,
            **data,
        )
    )
    if not args.quiet:
        print(file=sys.stderr)
    print("| method | CR (%) | GR (%) | SADE (m) | ms / scene |")
    print("|---|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['method']} | {100 * r['collision_rate']:.2f} ± {100 * r['collision_rate_std']:.2f} "
            f"| {100 * r['goal_reach_rate']:.2f} ± {100 * r['goal_reach_rate_std']:.2f} "
            f"| {r['sade']:.3f} ± {r['sade_std']:.3f} | {r['ms_per_scene']:.1f} |"
        )
    print(f"{rows[0]['scenes']} scenes, {rows[0]['targets']} targets, {args.samples} seeds")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def _eval_closedloop(args: argparse.Namespace) -> int:
    checkpoint = _checkpoint(args.checkpoint)
    if args.json:
        _writable_file(args.json, "--json")
    data = _data(args.data, args.first_seed, args.densities)
    if "," in args.schedule:
        raise ConfigError(f"--schedule takes one schedule, got {args.schedule!r}")
    ((_, schedule, steps),) = _schedules(args.schedule)
    rows = json.loads(
        _core.eval_closedloop(
            str(checkpoint),
            _progress(args),
            scenes=args.scenes,
            first=0,
            replan_every=args.replan_every,
            horizon=args.horizon,
            schedule=schedule,
            steps=steps,
            **data,
        )
    )
    if not args.quiet:
        print(file=sys.stderr)
    print("| method | collision (%) | off-road (%) | log displacement (m) | plan consistency (m) | agent-steps/s | vehicles / scene |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        pc = r["plan_consistency_m"]
        pc_text = "-" if pc is None or pc != pc else f"{pc:.3f}"
        print(
            f"| {r['method']} | {100 * r['collision_rate']:.2f} | {100 * r['offroad_rate']:.2f} "
            f"| {r['log_displacement_m']:.2f} | {pc_text} | {r['agent_steps_per_s']:.0f} | {r['agents_per_scene']:.1f} |"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mdgsim", description="mdgsim: fast traffic simulation on real driving logs")
    sub = p.add_subparsers(dest="command", required=True)
    ins = sub.add_parser("inspect", help="summarise one scenario of a WOMD TFRecord or GPUDrive/Nocturne JSON file")
    ins.add_argument("path", help="scenario file")
    ins.add_argument("--index", type=_bounded(0, 2**31), default=0, help="which scenario of the file (0-based, default 0)")
    ins.add_argument("--json", action="store_true", help="print a JSON object instead of a summary")
    ins.add_argument("--format", choices=FORMATS, default=None, help="file format (default: from the file name)")
    ins.set_defaults(func=_inspect)
    ren = sub.add_parser(
        "render",
        help="write a GIF of a closed-loop rollout",
        description="Run a scenario closed loop with built-in controllers and write a top-down GIF "
        "(agents coloured by controller: blue log, orange IDM, grey constant velocity / static; the SDC outlined).",
    )
    ren.add_argument("scenario", help="scenario file, or builtin:FAMILY[:SEED] (" + ", ".join(FAMILIES) + ")")
    ren.add_argument("--out", required=True, help="GIF file to write")
    ren.add_argument("--index", type=_bounded(0, 2**31), default=0, help="which scenario of the file (0-based, default 0)")
    ren.add_argument("--format", choices=FORMATS, default=None, help="file format (default: from the file name)")
    ren.add_argument("--sdc", choices=("idm", "log", "constant_velocity", "static"), default="idm", help="SDC controller")
    ren.add_argument("--background", choices=("idm", "log", "mdg"), default="idm",
                     help="everyone else (default idm; mdg: MDG drives the vehicles)")
    ren.add_argument("--checkpoint", default="pretrained", help="the MDG checkpoint of --background mdg")
    ren.add_argument("--replan-every", type=_bounded(1, 1000), default=10,
                     help="steps between MDG's plans with --background mdg (default 10: 1 Hz)")
    ren.add_argument("--view", choices=NAMES["render_views"], default="sdc", help="centre on the SDC or show everything")
    ren.add_argument("--radius", type=_positive_float, default=50.0, help="metres from the SDC to the nearer border (view sdc)")
    ren.add_argument("--width", type=_bounded(1, 8192), default=400)
    ren.add_argument("--height", type=_bounded(1, 8192), default=400)
    ren.add_argument("--horizon", type=_bounded(1, 10_000), default=None, help="steps to simulate (default: to the end of the log)")
    ren.add_argument("--fps", type=_bounded(1, 100), default=10)
    ren.set_defaults(func=_render)
    tr = sub.add_parser(
        "train",
        help="train MDG on built-in scenarios or scenario files",
        description="Train MDG with masked denoising: AdamW with warm-up and decay, gradient clipping, "
        "a progress bar, losses.csv and loss.png, checkpoints (model.safetensors with .json and .optim) in --out.",
    )
    tr.add_argument("--out", required=True, help="output directory")
    tr.add_argument("--preset", choices=("cpu-small", "paper"), default="cpu-small")
    tr.add_argument(
        "--data", nargs="+", default=["builtin"],
        help="builtin[:FAMILY,...] (scenes generated from seeds) or scenario files / globs (streamed)",
    )
    tr.add_argument("--first-seed", type=_bounded(0, 2**63), default=0, help="seed of the first built-in scene (default 0)")
    tr.add_argument("--steps", type=_bounded(1, 10**9), default=1000, help="optimiser steps of the whole run")
    tr.add_argument("--batch-size", type=_bounded(1, 1024), default=4, help="scenes per step")
    tr.add_argument("--seed", type=_bounded(0, 2**63), default=0, help="seed of the weights, masks and noise")
    tr.add_argument("--checkpoint-every", type=_bounded(1, 10**9), default=200)
    tr.add_argument("--resume", nargs="?", const="last", default=None,
                    help="continue from a checkpoint (default: the one in --out)")
    tr.add_argument("--densities", default=None, metavar="D,D,...",
                    help="built-in traffic densities cycled over the seeds, e.g. 0.5,1,1.5,2 (default 1)")
    tr.add_argument("--eval-every", type=_bounded(0, 10**9), default=0,
                    help="score the model open loop every N steps into eval.csv, the learning curve (default 0: never)")
    tr.add_argument("--eval-scenes", type=_bounded(1, 10_000), default=24,
                    help="held-out built-in scenes of each evaluation (seeds from 1,000,000; default 24)")
    tr.add_argument("--eval-samples", type=_bounded(1, 64), default=2, help="samples per scene of each evaluation")
    tr.add_argument("--ema", type=_ema_decay, default=0.999, metavar="DECAY",
                    help="keep a moving average of the weights with this decay per step beside each checkpoint, "
                    "model.ema.safetensors, scored by the learning curve (default 0.999; 0: none)")
    tr.add_argument("--max-minutes", type=_positive_float, default=None, help="stop with a checkpoint after this long")
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config setting, e.g. --set learning_rate=1e-3 (repeatable)")
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=_train)
    ev = sub.add_parser(
        "eval-openloop",
        help="score a checkpoint open loop: CR, OR, SADE, minSADE against constant velocity and IDM",
    )
    ev.add_argument("checkpoint", help="checkpoint file, or 'pretrained'")
    ev.add_argument("--data", nargs="+", default=["builtin"], help="as for train (default builtin)")
    ev.add_argument("--first-seed", type=_bounded(0, 2**63), default=1_000_000,
                    help="seed of the first built-in scene (default 1000000, past the training seeds)")
    ev.add_argument("--scenes", type=_bounded(1, 10**7), default=100)
    ev.add_argument("--samples", type=_bounded(1, 1024), default=6, help="samples per scene of each MDG schedule")
    ev.add_argument("--schedules", default="one_step,time:5,agents:5",
                    help="comma-separated: one_step, time:L, agents:L")
    ev.add_argument("--seed", type=_bounded(0, 2**63), default=0)
    ev.add_argument("--no-baselines", action="store_true", help="skip constant velocity, IDM and the log")
    ev.add_argument("--json", default=None, help="also write the scores to this JSON file")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=_eval_openloop)
    eg = sub.add_parser(
        "eval-guidance",
        help="score goal guidance (the paper's controllable generation): CR, GR, SADE and runtime",
        description="The target agents (objects of interest; tracks to predict on files; else up to 8 vehicles "
        "nearest the SDC) get their logged final positions as goals; all other agents are generated.",
    )
    eg.add_argument("checkpoint", help="checkpoint file, or 'pretrained'")
    eg.add_argument("--data", nargs="+", default=["builtin"], help="as for train (default builtin)")
    eg.add_argument("--first-seed", type=_bounded(0, 2**63), default=1_000_000,
                    help="seed of the first built-in scene (default 1000000, past the training seeds)")
    eg.add_argument("--scenes", type=_bounded(1, 10**7), default=100)
    eg.add_argument("--samples", type=_bounded(1, 64), default=3, help="seeds per scene (the spread is over them)")
    eg.add_argument("--steps", default="1,5,10", help="guided denoising steps along agents, comma-separated")
    eg.add_argument("--alpha", type=float, default=0.8, help="guidance alpha in (0, 1] (default 0.8)")
    eg.add_argument("--seed", type=_bounded(0, 2**63), default=0)
    eg.add_argument("--json", default=None, help="also write the rows to this JSON file")
    eg.add_argument("--quiet", action="store_true", help="no progress bar")
    eg.set_defaults(func=_eval_guidance)
    ec = sub.add_parser(
        "eval-closedloop",
        help="run every vehicle closed loop with MDG (with and without reuse), IDM and the log: "
        "collision and off-road per agent-step, plan consistency, speed",
    )
    ec.add_argument("checkpoint", help="checkpoint file, or 'pretrained'")
    ec.add_argument("--data", nargs="+", default=["builtin"], help="as for train (default builtin)")
    ec.add_argument("--first-seed", type=_bounded(0, 2**63), default=1_000_000,
                    help="seed of the first built-in scene (default 1000000, past the training seeds)")
    ec.add_argument("--densities", default=None, metavar="D,D,...", help="built-in traffic densities (default 1)")
    ec.add_argument("--scenes", type=_bounded(1, 10**7), default=50)
    ec.add_argument("--replan-every", type=_bounded(1, 1000), default=10, help="steps between MDG's plans (default 10: 1 Hz)")
    ec.add_argument("--horizon", type=_bounded(1, 10_000), default=None, help="steps per scene (default: to the end of the log)")
    ec.add_argument("--schedule", default="one_step", help="MDG's schedule: one_step, time:L or agents:L")
    ec.add_argument("--json", default=None, help="also write the rows to this JSON file")
    ec.add_argument("--quiet", action="store_true", help="no progress bar")
    ec.set_defaults(func=_eval_closedloop)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mdgsim`` console script; returns the exit status."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(raw)
    args.argv = raw
    try:
        return int(args.func(args))
    except MdgsimError as e:
        print(f"mdgsim: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        # A file the OS refused (permissions, a full disk) after the checks above.
        print(f"mdgsim: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
