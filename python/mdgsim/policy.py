"""MDG (Masked Denoising Generation): sample joint futures of the agents of
a scenario or a running env from a trained checkpoint.

>>> import mdgsim
>>> policy = mdgsim.MDGPolicy.pretrained()
>>> scene = mdgsim.embedded("highway", 7)
>>> traj, ids = policy.sample(scene, schedule="time", steps=5, num_samples=4, seed=0)
>>> traj.shape   # [S, N, T, (x, y, heading)]: this scene has 24 agents
(4, 24, 80, 3)

The model sees the ``N`` agents nearest the SDC (the SDC first) and
predicts every one of them jointly; ``ids`` holds their track ids in row
order. Positions are in the scenario frame (metres, radians), one row per
0.1 s simulator step after the current one.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import CheckpointError, ConfigError

#: File name of the checkpoint shipped inside the package.
PRETRAINED_FILE = "mdg_cpu_small.safetensors"

SCHEDULES = ("one_step", "time", "agents", "custom")

#: Most samples one call draws (``mdgsim_policy::config::limits::SAMPLES``).
MAX_SAMPLES = 1024
#: Most denoising steps of a schedule.
MAX_STEPS = 1000


def _int_arg(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ConfigError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")
    return int(value)


class MDGPolicy:
    """A trained MDG model.

    Load one with :meth:`load` (a ``.safetensors`` file written by
    ``mdgsim train``, with its ``.json`` metadata beside it) or
    :meth:`pretrained` (the ``cpu-small`` checkpoint shipped with mdgsim).
    """

    def __init__(self, core: Any) -> None:
        self._core = core
        self.metadata: dict[str, Any] = json.loads(core.metadata_json)
        #: The model's settings (``MdgConfig``), e.g. ``config["agents"]``.
        self.config: dict[str, Any] = self.metadata["config"]

    @classmethod
    def load(cls, path: str | Path) -> MDGPolicy:
        """Loads a checkpoint; raises :class:`mdgsim.CheckpointError` naming
        the file and the tensor when it does not fit the model."""
        try:
            p = Path(path)
        except TypeError:
            raise CheckpointError(f"checkpoint path must be a str or path, got {type(path).__name__}", file=repr(path)) from None
        if not p.is_file():
            raise CheckpointError(f"{p}: no such checkpoint", file=str(p))
        return cls(_core.MdgPolicy.load(str(p)))

    @classmethod
    def pretrained(cls) -> MDGPolicy:
        """The ``cpu-small`` checkpoint trained on built-in scenarios and
        shipped with the package (see ``docs/mdg.md`` for how it was trained
        and its open-loop scores)."""
        path = resources.files("mdgsim").joinpath("weights", PRETRAINED_FILE)
        with resources.as_file(path) as p:
            return cls.load(p)

    @property
    def path(self) -> Path:
        """The checkpoint file."""
        return Path(self._core.path)

    @property
    def agents(self) -> int:
        """Agent rows N of the model."""
        return int(self.config["agents"])

    @property
    def horizon(self) -> int:
        """Predicted simulator steps T (0.1 s each)."""
        return int(self.config["horizon"])

    def sample(
        self,
        scene_or_env: Any,
        schedule: str = "one_step",
        steps: int = 1,
        num_samples: int = 1,
        seed: int = 0,
        order: list[int] | None = None,
        masks: npt.ArrayLike | None = None,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]:
        """Joint future trajectories of the scene's agents.

        Args:
            scene_or_env: a :class:`mdgsim.Scenario` (taken at its current
                time index) or an mdgsim env (``parallel_env``, ``Ego-v0``,
                taken at its current state).
            schedule: ``"one_step"``; ``"time"`` (``steps`` denoising steps
                along the action steps); ``"agents"`` (``steps`` groups of
                agents fixed one after another, in ``order`` of track ids,
                default nearest the SDC first); ``"custom"`` with ``masks``.
            steps: denoising steps L of the ``time`` and ``agents`` schedules.
            num_samples: S joint samples.
            seed: the same seed gives the same samples.
            order: track ids, for the ``agents`` schedule.
            masks: ``[L + 1, N, T_a]`` noise levels (uint8), for ``custom``:
                the first all ``K``, the last all 0, never rising.

        Returns:
            ``(trajectories, track_ids)``: ``[S, N, T, 3]`` float32
            ``(x, y, heading)`` after each 0.1 s step in the scenario frame,
            and the ``[N]`` track ids of the rows (``N`` at most the model's
            agent rows: fewer when the scene has fewer agents).
        """
        if schedule not in SCHEDULES:
            raise ConfigError(f"unknown schedule {schedule!r}: expected one of {', '.join(SCHEDULES)}")
        source = getattr(scene_or_env, "unwrapped", scene_or_env)
        source = getattr(source, "_core", source)
        steps = _int_arg("steps", steps, 1, MAX_STEPS)
        num_samples = _int_arg("num_samples", num_samples, 1, MAX_SAMPLES)
        seed = _int_arg("seed", seed, 0, 2**64 - 1)
        if order is not None:
            try:
                order = [_int_arg("order[i]", i, -(2**63), 2**63 - 1) for i in order]
            except TypeError:
                raise ConfigError(f"order must be a list of track ids, got {order!r}") from None
        m = None
        if masks is not None:
            try:
                raw = np.asarray(masks)
            except Exception as e:  # noqa: BLE001 - anything numpy cannot read is a bad mask
                raise ConfigError(f"masks cannot be read as an array: {e}") from None
            if raw.ndim != 3:
                raise ConfigError(f"masks must have shape [L + 1, N, T_a], got {raw.shape}")
            if raw.shape[0] > MAX_STEPS + 1:
                raise ConfigError(f"masks hold {raw.shape[0]} levels, over the limit of {MAX_STEPS + 1}")
            if raw.dtype.kind not in "biu" or (raw.size and (raw.min() < 0 or raw.max() > 255)):
                raise ConfigError(f"masks must be integer noise levels in [0, 255], got dtype {raw.dtype}")
            m = np.ascontiguousarray(raw, dtype=np.uint8)
        traj, ids = self._core.sample(
            source,
            schedule=schedule,
            steps=steps,
            num_samples=num_samples,
            seed=seed,
            order=order,
            masks=m,
        )
        return traj, ids

    def __repr__(self) -> str:
        c = self.config
        return (
            f"MDGPolicy({self.path.name}: D={c['dim']}, N={c['agents']}, "
            f"T={c['horizon']}, trained {self.metadata['step']} steps)"
        )
