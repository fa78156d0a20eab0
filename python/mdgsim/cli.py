"""The ``mdgsim`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from .errors import MdgsimError
from .loading import FORMATS, load_scenario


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


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mdgsim", description="mdgsim: fast traffic simulation on real driving logs")
    sub = p.add_subparsers(dest="command", required=True)
    ins = sub.add_parser("inspect", help="summarise one scenario of a WOMD TFRecord or GPUDrive/Nocturne JSON file")
    ins.add_argument("path", help="scenario file")
    ins.add_argument("--index", type=int, default=0, help="which scenario of the file (0-based, default 0)")
    ins.add_argument("--json", action="store_true", help="print a JSON object instead of a summary")
    ins.add_argument("--format", choices=FORMATS, default=None, help="file format (default: from the file name)")
    ins.set_defaults(func=_inspect)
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
