"""What the subcommands share: argument types that turn bad values into
usage errors, checks of output paths made before any long work, the data
and checkpoint arguments, the argparse parents of the evaluation
commands, and progress bars (tqdm: rate and time left)."""

from __future__ import annotations

import argparse
import glob
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..errors import ConfigError
from ..loading import FAMILIES
from ..selectors import LIMITS, NAMES

#: Seed of the first held-out built-in scene: past every training seed.
HELD_OUT_SEED = 1_000_000


def bounded(lo: int, hi: int) -> Callable[[str], int]:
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


def positive_float(text: str) -> float:
    """An argparse type: a positive finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{v} must be a positive finite number")
    return v


def writable_file(path: str | Path, what: str) -> Path:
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


def writable_dir(path: str | Path, what: str) -> Path:
    """``path`` as a directory that can be written (created if missing)."""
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


def checkpoint(spec: str) -> Path:
    """A checkpoint file, or ``pretrained`` for the shipped one."""
    from ..policy import MDGPolicy

    path = MDGPolicy.pretrained().path if spec == "pretrained" else Path(spec)
    if not path.exists():
        raise ConfigError(f"no checkpoint at {path}")
    return path


def densities(text: str) -> list[float]:
    """``0.5,1,2`` as traffic densities in ``(0, LIMITS["density"]]``."""
    try:
        out = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--densities expects comma-separated numbers, got {text!r}") from None
    top = LIMITS["density"]
    bad = [d for d in out if not (math.isfinite(d) and 0 < d <= top)]
    if bad or not out:
        raise ConfigError(f"--densities must be numbers in (0, {top:g}], got {text!r}")
    return out


def data(specs: Sequence[str], first_seed: int, density_text: str | None = None) -> dict[str, Any]:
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
            "densities": densities(density_text) if density_text else [],
        }
    if density_text:
        raise ConfigError("--densities applies to built-in data only")
    paths: list[str] = []
    for spec in specs:
        hits = sorted(glob.glob(spec)) if any(c in spec for c in "*?[") else [spec]
        if not hits:
            raise ConfigError(f"no scenario file matches {spec!r}")
        paths.extend(hits)
    return {"data": "files", "paths": paths}


def schedules(spec: str) -> list[tuple[str, str, int]]:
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
        if not 1 <= n <= LIMITS["schedule_steps"]:
            raise ConfigError(f"schedule {item!r}: L must be in [1, {int(LIMITS['schedule_steps'])}]")
        label = "MDG 1-step" if name == "one_step" else f"MDG {name} {n}-step"
        out.append((label, name, n))
    return out


def data_parent(first_seed: int, help_first: str) -> argparse.ArgumentParser:
    """``--data`` and ``--first-seed``, shared by train and the evaluations."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument(
        "--data", nargs="+", default=["builtin"],
        help="builtin[:FAMILY,...] (scenes generated from seeds) or scenario files / globs (streamed)",
    )
    p.add_argument("--first-seed", type=bounded(0, 2**63), default=first_seed, help=help_first)
    return p


def quiet_parent() -> argparse.ArgumentParser:
    """``--quiet``: no progress bar."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def evaluation_parent(default_scenes: int) -> argparse.ArgumentParser:
    """What every evaluation takes: the checkpoint, held-out data, the
    number of scenes, ``--json`` and ``--quiet``."""
    p = argparse.ArgumentParser(
        add_help=False,
        parents=[
            data_parent(HELD_OUT_SEED, f"seed of the first built-in scene (default {HELD_OUT_SEED}, past the training seeds)"),
            quiet_parent(),
        ],
    )
    p.add_argument("checkpoint", help="checkpoint file, or 'pretrained'")
    p.add_argument("--scenes", type=bounded(1, 10**7), default=default_scenes)
    p.add_argument("--json", default=None, help="also write the results to this JSON file")
    return p


def scene_progress(args: argparse.Namespace) -> tuple[Callable[[int], None], Callable[[], None]]:
    """A progress bar over ``args.scenes`` scenes (none with ``--quiet``):
    ``(on_scene(done), close())``."""
    if args.quiet:
        return (lambda _k: None), (lambda: None)
    bar = tqdm(total=args.scenes, unit="scene", dynamic_ncols=True, leave=True)

    def on_scene(k: int) -> None:
        bar.update(k - bar.n)

    return on_scene, bar.close
