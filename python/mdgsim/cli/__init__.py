"""The ``mdgsim`` command line: one module per family of subcommands
(:mod:`.scenes`: inspect, render; :mod:`.train`; :mod:`.evaluate`: the
three evaluations; :mod:`.bench`: the planner benchmark; :mod:`.wosac`: the Sim Agents metrics), sharing arguments through argparse parents
(:mod:`.common`)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..errors import MdgsimError
from . import bench, evaluate, scenes, train, wosac


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand."""
    p = argparse.ArgumentParser(prog="mdgsim", description="mdgsim: fast traffic simulation on real driving logs")
    sub = p.add_subparsers(dest="command", required=True)
    scenes.add_commands(sub)
    train.add_commands(sub)
    evaluate.add_commands(sub)
    bench.add_commands(sub)
    wosac.add_commands(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mdgsim`` console script; returns the exit status."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(raw)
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
