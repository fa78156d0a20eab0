"""``mdgsim inspect`` (summarise a scenario) and ``mdgsim render`` (a GIF
of a closed-loop rollout)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from .. import _core
from ..errors import ConfigError
from ..loading import FAMILIES, FORMATS, embedded, load_scenario
from ..selectors import LIMITS, NAMES
from .common import bounded, checkpoint, positive_float, writable_file


def human_summary(summary: dict[str, Any], path: str, index: int) -> str:
    """``Scenario.summary()`` as lines for a person."""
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
        f"  map features     {summary['num_map_features']}: " + ", ".join(f"{v} {k}" for k, v in mt.items()),
        f"  polyline points  {summary['map_polyline_points']}",
        f"  signal steps     {summary['dynamic_map_states_steps']} ({summary['signal_lane_states']} lane states)",
        f"  lane graph       {summary['lane_connectivity'].replace('_', ' ')}",
    ]
    return "\n".join(lines)


def run_inspect(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.path, index=args.index, format=args.format)
    summary = scenario.summary()
    print(json.dumps(summary, indent=2) if args.json else human_summary(summary, args.path, args.index))
    return 0


def scenario_of(spec: str, index: int, format: str | None) -> Any:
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


def run_render(args: argparse.Namespace) -> int:
    writable_file(args.out, "--out")
    scenario = scenario_of(args.scenario, args.index, args.format)
    traffic = None
    if args.background == "mdg":
        from ..policy import MDGPolicy, MDGTraffic

        traffic = MDGTraffic(
            MDGPolicy.load(checkpoint(args.checkpoint)), replan_every=args.replan_every, route_from=args.route_from
        )._core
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


def add_commands(sub: Any) -> None:
    """Registers ``inspect`` and ``render``."""
    source = argparse.ArgumentParser(add_help=False)
    source.add_argument("--index", type=bounded(0, 2**31), default=0, help="which scenario of the file (0-based, default 0)")
    source.add_argument("--format", choices=FORMATS, default=None, help="file format (default: from the file name and content)")
    ins = sub.add_parser(
        "inspect", parents=[source], help="summarise one scenario of a WOMD TFRecord or GPUDrive/Nocturne JSON file"
    )
    ins.add_argument("path", help="scenario file")
    ins.add_argument("--json", action="store_true", help="print a JSON object instead of a summary")
    ins.set_defaults(func=run_inspect)
    side = int(LIMITS["render_side"])
    ren = sub.add_parser(
        "render",
        parents=[source],
        help="write a GIF of a closed-loop rollout",
        description="Run a scenario closed loop with built-in controllers and write a top-down GIF "
        "(agents coloured by controller: blue log, orange IDM, grey constant velocity / static; the SDC outlined).",
    )
    ren.add_argument("scenario", help="scenario file, or builtin:FAMILY[:SEED] (" + ", ".join(FAMILIES) + ")")
    ren.add_argument("--out", required=True, help="GIF file to write")
    ren.add_argument("--sdc", choices=NAMES["builtin_controllers"], default="idm", help="SDC controller")
    ren.add_argument("--background", choices=("idm", "log", "mdg"), default="idm",
                     help="everyone else (default idm; mdg: MDG drives the vehicles)")
    ren.add_argument("--checkpoint", default="pretrained", help="the MDG checkpoint of --background mdg")
    ren.add_argument("--replan-every", type=bounded(1, 1000), default=10,
                     help="steps between MDG's plans with --background mdg (default 10: 1 Hz)")
    ren.add_argument("--route-from", choices=NAMES["route_sources"], default="log",
                     help="routes of --background mdg's route guidance: the logged paths (reads the future) "
                     "or the lane graph toward each vehicle's own predicted endpoint (history only)")
    ren.add_argument("--view", choices=NAMES["render_views"], default="sdc", help="centre on the SDC or show everything")
    ren.add_argument("--radius", type=positive_float, default=50.0, help="metres from the SDC to the nearer border (view sdc)")
    ren.add_argument("--width", type=bounded(1, side), default=400)
    ren.add_argument("--height", type=bounded(1, side), default=400)
    ren.add_argument("--horizon", type=bounded(1, int(LIMITS["horizon"])), default=None,
                     help="steps to simulate (default: to the end of the log)")
    ren.add_argument("--fps", type=bounded(1, int(LIMITS["render_fps"])), default=10)
    ren.set_defaults(func=run_render)
