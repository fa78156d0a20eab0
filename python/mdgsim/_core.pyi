"""Type stubs of the native module ``mdgsim._core`` (kept true by ``mypy.stubtest`` in the test suite)."""

import os
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "BUILTIN_MAX_TRACKS_TO_PREDICT",
    "bench_plots",
    "bench_row",
    "bench_run",
    "bench_summarise",
    "check_selectors",
    "Env",
    "MdgActor",
    "MdgPolicy",
    "MdgTraffic",
    "Scenario",
    "ScenarioReader",
    "ScenarioDataset",
    "VecEnv",
    "__version__",
    "available_threads",
    "controlled_count",
    "embedded",
    "eval_closedloop",
    "eval_guidance",
    "eval_openloop",
    "limits",
    "names",
    "load_scenario",
    "render_rollout",
    "replan_suffix",
    "save_scenarios",
    "train",
    "wosac_aggregate",
    "wosac_joint_scene",
    "wosac_score_joint_scenes",
    "wosac_score",
    "wosac_simulate",
    "wosac_write_submission",
]
__version__: str
BUILTIN_MAX_TRACKS_TO_PREDICT: int

@final
class Scenario:
    """One recorded driving scene (tracks, map, signals), re-centred on ``origin``."""

    @property
    def scenario_id(self) -> str: ...
    @property
    def num_timesteps(self) -> int: ...
    @property
    def current_time_index(self) -> int: ...
    @property
    def sdc_track_index(self) -> int | None: ...
    @property
    def num_tracks(self) -> int: ...
    @property
    def origin(self) -> tuple[float, float, float]: ...
    @property
    def timestamps(self) -> npt.NDArray[np.float64]: ...
    @property
    def track_ids(self) -> npt.NDArray[np.int64]: ...
    @property
    def track_types(self) -> list[str]: ...
    @property
    def tracks_to_predict(self) -> list[tuple[int, int]]: ...
    @property
    def objects_of_interest(self) -> list[int]: ...
    def trajectories(self) -> npt.NDArray[np.float32]: ...
    def valid(self) -> npt.NDArray[np.bool_]: ...
    def map_features(self) -> list[dict[str, Any]]: ...
    def signal_states(self) -> list[list[tuple[int, str, tuple[float, float, float]]]]: ...
    def summary(self) -> dict[str, Any]: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(
        data: bytes, origin: tuple[float, float, float] | None = None, derived_connectivity: bool = False
    ) -> Scenario: ...
    def __reduce__(self) -> Any: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __hash__(self) -> int: ...

@final
class ScenarioReader:
    """Streams the scenarios of one file, one record at a time."""

    def __new__(cls, path: str | os.PathLike[str], format: str | None = None) -> ScenarioReader: ...
    def __iter__(self) -> ScenarioReader: ...
    def __next__(self) -> Scenario: ...

@final
class ScenarioDataset:
    """Scenarios of many shards decoded on demand (lazy index, bounded cache, prefetch thread)."""

    def __new__(
        cls,
        paths: list[str],
        format: str | None = None,
        cache_dir: str | None = None,
        cache_scenarios: int = 32,
        prefetch: int = 2,
    ) -> ScenarioDataset: ...
    def __len__(self) -> int: ...
    def get(self, index: int) -> Scenario: ...
    def locate(self, index: int) -> tuple[str, int]: ...
    def cached(self) -> int: ...
    def files(self) -> list[str]: ...

def load_scenario(path: str | os.PathLike[str], format: str | None = None, index: int = 0) -> Scenario: ...
def save_scenarios(path: str | os.PathLike[str], scenarios: list[Scenario], gzip: bool = False) -> int: ...
def embedded(family: str, seed: int, density: float = 1.0) -> Scenario: ...

@final
class Env:
    """One scene with controlled agents (the core of the parallel and ego envs)."""

    def __new__(cls, scenario: Scenario, config: dict[str, Any]) -> Env: ...
    @staticmethod
    def info_names() -> list[str]: ...
    def agent_ids(self) -> list[int]: ...
    def agent_types(self) -> list[str]: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    def obs_bounds(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def obs_blocks(self) -> list[tuple[str, int, int]]: ...
    def action_physical_bounds(self) -> tuple[list[float], list[float]]: ...
    @property
    def t(self) -> int: ...
    @property
    def episode_over(self) -> bool: ...
    def running(self) -> npt.NDArray[np.bool_]: ...
    def reset(self) -> tuple[npt.NDArray[np.float32], list[dict[str, Any]]]: ...
    def step(
        self, actions: npt.NDArray[np.float32]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        list[dict[str, Any]],
    ]: ...
    def set_names(self, names: list[str]) -> None: ...
    def step_named(
        self, actions: dict[str, Any], check: Any
    ) -> tuple[
        dict[str, npt.NDArray[np.float32]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
        list[str],
    ]: ...
    def state(self, slots: int, rows: int) -> npt.NDArray[np.float32]: ...
    @staticmethod
    def state_features() -> int: ...
    def episode_actions(self) -> npt.NDArray[np.float32]: ...
    def replay(self, actions: npt.NDArray[np.float32]) -> None: ...
    def copy(self) -> Env: ...
    def render(
        self, width: int = 400, height: int = 400, view: str = "sdc", radius_m: float = 50.0
    ) -> npt.NDArray[np.uint8]: ...

@final
class VecEnv:
    """Many scenes stepped together into caller-owned NumPy buffers."""

    def __new__(
        cls,
        scenarios: list[Scenario] | ScenarioDataset,
        config: dict[str, Any],
        num_envs: int,
        slots: int,
        seed: int,
        threads: int,
    ) -> VecEnv: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def slots(self) -> int: ...
    def scenario_indices(self) -> list[int]: ...
    def obs_bounds(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def reset(self, seed: int, obs: Any, mask: Any) -> None: ...
    def step(
        self,
        actions: Any,
        obs: Any,
        rewards: Any,
        terminated: Any,
        truncated: Any,
        mask: Any,
        episode_done: Any,
    ) -> None: ...
    def snapshot(self) -> list[tuple[int, int, npt.NDArray[np.float32]]]: ...
    def restore(self, seed: int, scenes: list[tuple[int, int, npt.NDArray[np.float32]]]) -> None: ...
    def copy(self) -> VecEnv: ...

def controlled_count(scenario: Scenario, config: dict[str, Any]) -> int: ...
def limits() -> list[tuple[str, float]]: ...
def names() -> list[tuple[str, list[str]]]: ...
def check_selectors(items: list[Any], argument: str) -> None: ...
def render_rollout(
    scenario: Scenario,
    path: str | os.PathLike[str],
    sdc: str = "idm",
    background: str = "idm",
    width: int = 400,
    height: int = 400,
    view: str = "sdc",
    radius_m: float = 50.0,
    horizon: int | None = None,
    fps: int = 10,
    traffic: MdgTraffic | None = None,
) -> int: ...

@final
class MdgPolicy:
    @staticmethod
    def load(path: str | os.PathLike[str]) -> MdgPolicy: ...
    @staticmethod
    def from_bytes(weights: bytes, metadata_json: str, path: str | os.PathLike[str]) -> MdgPolicy: ...
    def traffic_from_json(self, options_json: str) -> MdgTraffic: ...
    def __copy__(self) -> MdgPolicy: ...
    def __deepcopy__(self, memo: Any, /) -> MdgPolicy: ...
    @property
    def metadata_json(self) -> str: ...
    @property
    def path(self) -> str: ...
    def sample(
        self,
        source: Scenario | Env,
        schedule: str = "one_step",
        steps: int = 1,
        num_samples: int = 1,
        seed: int = 0,
        order: list[int] | None = None,
        masks: npt.NDArray[np.uint8] | None = None,
        targets: list[int] | None = None,
        goals: list[tuple[float, float]] | None = None,
        guidance_alpha: float = 0.8,
        objective: Any | None = None,
        keep_apart: bool = True,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]: ...
    def traffic(
        self,
        replan_every: int = 10,
        reuse: bool = True,
        schedule: str = "one_step",
        steps: int = 1,
        reuse_level: int = 1,
        known_log: bool = True,
        seed: int = 0,
        route_guidance: bool = True,
        guidance_alpha: float = 0.8,
        route_from: str = "log",
        keep_apart: bool = True,
    ) -> MdgTraffic: ...

@final
class MdgTraffic:
    def options_json(self) -> str: ...
    def __copy__(self) -> MdgTraffic: ...
    def __deepcopy__(self, memo: Any, /) -> MdgTraffic: ...

@final
class MdgActor:
    def __new__(cls, traffic: MdgTraffic) -> MdgActor: ...
    def act(self, env: Env) -> npt.NDArray[np.float32]: ...
    def copy(self) -> MdgActor: ...
    def stats(self) -> tuple[int, int, float]: ...

def train(
    out_dir: str | os.PathLike[str],
    on_step: Any,
    preset_name: str = "cpu-small",
    steps: int = 1000,
    batch_size: int = 4,
    seed: int = 0,
    checkpoint_every: int = 200,
    resume: str | os.PathLike[str] | None = None,
    init: str | os.PathLike[str] | None = None,
    max_seconds: float | None = None,
    notes: str = ...,
    data: str = "builtin",
    families: list[str] = ...,
    first_seed: int = 0,
    paths: list[str | os.PathLike[str]] = ...,
    overrides_json: str | None = None,
    eval_every: int = 0,
    eval_scenes: int = 24,
    eval_samples: int = 2,
    densities: list[float] = ...,
    ema_decay: float = 0.999,
) -> dict[str, Any]: ...
def eval_openloop(
    checkpoint: str | os.PathLike[str],
    on_scene: Any,
    schedules: list[tuple[str, str, int]],
    scenes: int = 100,
    first: int = 0,
    samples: int = 6,
    seed: int = 0,
    baselines: bool = True,
    data: str = "builtin",
    families: list[str] = ...,
    first_seed: int = 0,
    paths: list[str | os.PathLike[str]] = ...,
    densities: list[float] = ...,
) -> str: ...
def eval_guidance(
    checkpoint: str | os.PathLike[str],
    on_scene: Any,
    steps: list[int],
    scenes: int = 100,
    first: int = 0,
    seeds: int = 3,
    seed: int = 0,
    alpha: float = 0.8,
    data: str = "builtin",
    families: list[str] = ...,
    first_seed: int = 0,
    paths: list[str | os.PathLike[str]] = ...,
) -> str: ...
def eval_closedloop(
    checkpoint: str | os.PathLike[str],
    on_scene: Any,
    scenes: int = 50,
    first: int = 0,
    replan_every: int = 10,
    horizon: int | None = None,
    data: str = "builtin",
    families: list[str] = ...,
    first_seed: int = 0,
    paths: list[str | os.PathLike[str]] = ...,
    densities: list[float] = ...,
    schedule: str = "one_step",
    steps: int = 1,
) -> str: ...
def bench_run(
    scenarios: list[Scenario | tuple[str, int]],
    indices: list[int],
    planners: list[tuple[str, MdgPolicy | None]],
    backgrounds: list[tuple[str, MdgPolicy | None]],
    ego: list[str],
    horizon: int | None,
    seed: int,
    threads: int,
) -> list[dict[str, Any]]: ...
def bench_summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]: ...
def bench_plots(dir: str | os.PathLike[str], rows: list[dict[str, Any]]) -> None: ...
def bench_row(env: Env, k: int, index: int, planner: str, background: str) -> dict[str, Any]: ...
def replan_suffix(name: str, bases: list[str]) -> tuple[str, int] | None: ...
def wosac_score(
    scenario_files: list[str | os.PathLike[str]], submission: str | os.PathLike[str], config: str
) -> list[dict[str, Any]]: ...
def wosac_simulate(
    scenarios: list[Any],
    indices: list[int],
    policy: str,
    model: MdgPolicy | None,
    rollouts: int,
    seed: int,
    config: str,
    threads: int,
    keep: bool,
) -> tuple[list[dict[str, Any]], list[bytes]]: ...
def wosac_aggregate(metrics: list[dict[str, Any]], config: str) -> dict[str, Any]: ...
def wosac_joint_scene(env: Env) -> bytes: ...
def wosac_score_joint_scenes(scenario: Scenario, scenes: list[bytes], config: str) -> tuple[dict[str, Any], bytes]: ...
def wosac_write_submission(
    path: str | os.PathLike[str], parts: list[bytes], method: str, closed_loop: bool
) -> None: ...

def available_threads() -> int: ...
