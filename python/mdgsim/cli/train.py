"""``mdgsim train``: a resumable MDG training run with a progress bar."""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .. import _core
from ..errors import ConfigError
from .common import bounded, checkpoint, data, data_parent, positive_float, quiet_parent, writable_dir


def overrides(pairs: list[str]) -> str | None:
    """``KEY=VALUE`` pairs (JSON values) as the JSON object of config overrides."""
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


def ema_decay(text: str) -> float:
    """An EMA decay in [0, 1) (0: no average)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}") from None
    if not 0.0 <= v < 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1), got {text!r}")
    return v


def run_train(args: argparse.Namespace) -> int:
    out = writable_dir(args.out, "--out")
    if args.init is not None and args.resume is not None:
        raise ConfigError("--init and --resume exclude each other: a resumed run keeps its own weights")
    resume = None
    if args.resume is not None:
        resume = Path(args.resume) if args.resume != "last" else out / "model.safetensors"
        if not resume.exists():
            raise ConfigError(f"--resume: no checkpoint at {resume}")
    init = None
    if args.init is not None:
        init = checkpoint(args.init)
    source = data(args.data, args.first_seed, args.densities)
    command = "mdgsim " + " ".join(shlex.quote(a) for a in (args.argv or []))
    bar: Any = None

    def on_step(p: dict[str, Any]) -> bool:
        nonlocal bar
        if args.quiet:
            return True
        if bar is None:
            bar = tqdm(total=p["steps"], initial=p["step"] - 1, unit="step", dynamic_ncols=True, mininterval=0.5)
        bar.update(p["step"] - bar.n)
        bar.set_postfix(
            loss=f"{p['total']:.4g}", L_d=f"{p['denoise']:.4g}", L_p=f"{p['predict']:.4g}",
            scenes_per_s=f"{p['samples_per_s']:.2f}", refresh=False,
        )
        return True

    try:
        summary = _core.train(
            str(out),
            on_step,
            preset_name=args.preset,
            steps=args.steps,
            batch_size=args.batch_size,
            seed=args.seed,
            checkpoint_every=args.checkpoint_every,
            resume=None if resume is None else str(resume),
            init=None if init is None else str(init),
            max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes,
            notes=f"trained with: {command}",
            overrides_json=overrides(args.set),
            eval_every=args.eval_every,
            eval_scenes=args.eval_scenes,
            eval_samples=args.eval_samples,
            ema_decay=args.ema,
            **source,
        )
    finally:
        if bar is not None:
            bar.close()
    state = "stopped early" if summary["stopped_early"] else "done"
    print(
        f"{state} at step {summary['step']}: mean loss of the last 50 steps {summary['final_loss']:.4g}; "
        f"checkpoint {summary['checkpoint']}, losses {out / 'losses.csv'}, curve {out / 'loss.png'}"
    )
    return 0


def add_commands(sub: Any) -> None:
    """Registers ``train``."""
    tr = sub.add_parser(
        "train",
        parents=[data_parent(0, "seed of the first built-in scene (default 0)"), quiet_parent()],
        help="train MDG on built-in scenarios or scenario files",
        description="Train MDG with masked denoising: AdamW with warm-up and decay, gradient clipping, "
        "a progress bar, losses.csv and loss.png, checkpoints (model.safetensors with .json and .optim) in --out.",
    )
    tr.add_argument("--out", required=True, help="output directory")
    tr.add_argument("--preset", choices=("cpu-small", "paper"), default="cpu-small")
    tr.add_argument("--steps", type=bounded(1, 10**9), default=1000, help="optimiser steps of the whole run")
    tr.add_argument("--batch-size", type=bounded(1, 1024), default=4, help="scenes per step")
    tr.add_argument("--seed", type=bounded(0, 2**63), default=0, help="seed of the weights, masks and noise")
    tr.add_argument("--checkpoint-every", type=bounded(1, 10**9), default=200)
    tr.add_argument("--resume", nargs="?", const="last", default=None,
                    help="continue from a checkpoint (default: the one in --out)")
    tr.add_argument("--init", default=None, metavar="CKPT",
                    help="warm start: a fresh run (step 0) from this checkpoint's weights, or 'pretrained' "
                    "for the shipped model's; the run's own config (e.g. --set actions=...) says what they learn")
    tr.add_argument("--densities", default=None, metavar="D,D,...",
                    help="built-in traffic densities cycled over the seeds, e.g. 0.5,1,1.5,2 (default 1)")
    tr.add_argument("--eval-every", type=bounded(0, 10**9), default=0,
                    help="score the model open loop every N steps into eval.csv, the learning curve (default 0: never)")
    tr.add_argument("--eval-scenes", type=bounded(1, 10_000), default=24,
                    help="held-out built-in scenes of each evaluation (seeds from 1,000,000; default 24)")
    tr.add_argument("--eval-samples", type=bounded(1, 64), default=2, help="samples per scene of each evaluation")
    tr.add_argument("--ema", type=ema_decay, default=0.999, metavar="DECAY",
                    help="keep a moving average of the weights with this decay per step beside each checkpoint, "
                    "model.ema.safetensors, scored by the learning curve (default 0.999; 0: none)")
    tr.add_argument("--max-minutes", type=positive_float, default=None, help="stop with a checkpoint after this long")
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config setting, e.g. --set learning_rate=1e-3 (repeatable)")
    tr.set_defaults(func=run_train)
