"""The ``mdgsim`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from . import _core
from .errors import ConfigError, MdgsimError
from .loading import FAMILIES, FORMATS, embedded, load_scenario


def _human(summary: dict[str, Any], path: str, index: int) -> str:
    tt = summary["track_types"]
    mt = summary["map_feature_types"]
    sdc = summary["sdc_track_index"]
    lines = [
        f"{path} [{index}]: scenario {summary['scenario_id']}",
        f"  timesteps        {summary['num_timesteps']} (current index {summary['current_time_index']})",
        f"  tracks           {summary['num_tracks']}: "
        + ", ".join(f"{tt[k]} {k}" for k in ("vehicle", "pedestrian", "cyclist", "other")),
        f"  valid states     {summary['valid_states']}",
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


def _render(args: argparse.Namespace) -> int:
    scenario = _scenario(args.scenario, args.index, args.format)
    frames = _core.render_rollout(
        scenario,
        args.out,
        sdc=args.sdc,
        background=args.background,
        width=args.width,
        height=args.height,
        view=args.view,
        radius_m=args.radius,
        horizon=args.horizon,
        fps=args.fps,
    )
    print(f"wrote {args.out}: {frames} frames of {args.width}x{args.height}")
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mdgsim", description="mdgsim: fast traffic simulation on real driving logs")
    sub = p.add_subparsers(dest="command", required=True)
    ins = sub.add_parser("inspect", help="summarise one scenario of a WOMD TFRecord or GPUDrive/Nocturne JSON file")
    ins.add_argument("path", help="scenario file")
    ins.add_argument("--index", type=int, default=0, help="which scenario of the file (0-based, default 0)")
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
    ren.add_argument("--index", type=int, default=0, help="which scenario of the file (0-based, default 0)")
    ren.add_argument("--format", choices=FORMATS, default=None, help="file format (default: from the file name)")
    ren.add_argument("--sdc", choices=("idm", "log", "constant_velocity", "static"), default="idm", help="SDC controller")
    ren.add_argument("--background", choices=("idm", "log"), default="idm", help="everyone else (default idm)")
    ren.add_argument("--view", choices=("sdc", "scene"), default="sdc", help="centre on the SDC or show everything")
    ren.add_argument("--radius", type=float, default=50.0, help="metres from the SDC to the nearer border (view sdc)")
    ren.add_argument("--width", type=int, default=400)
    ren.add_argument("--height", type=int, default=400)
    ren.add_argument("--horizon", type=int, default=None, help="steps to simulate (default: to the end of the log)")
    ren.add_argument("--fps", type=int, default=10)
    ren.set_defaults(func=_render)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mdgsim`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args))
    except MdgsimError as e:
        print(f"mdgsim: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
