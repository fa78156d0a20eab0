"""mdgsim: a fast Rust traffic simulator for driving research.

Multi-agent driving as a PettingZoo parallel env (``mdgsim.parallel_env()``),
the SDC alone as a Gymnasium env (``gymnasium.make("mdgsim/Ego-v0")``), and a
batched API for training throughput (:class:`VectorEnv`).

Load real driving logs (Waymo Open Motion Dataset TFRecord files, GPUDrive
and Nocturne JSON) as :class:`Scenario` objects, and sample the joint futures
of a scene's agents from the MDG behaviour model (:class:`MDGPolicy`)::

    import mdgsim
    for scenario in mdgsim.load_scenarios("training.tfrecord-00000-of-01000"):
        print(scenario.summary())
"""

from __future__ import annotations

import os as _os

# candle's pool for elementwise operations (read once, when the first tensor
# operation runs) spins between operations and competes with the matrix
# products' threads for a laptop's few cores; MDG's hot elementwise kernels
# and its training shards bring their own parallelism instead. Set
# CANDLE_NUM_THREADS before importing mdgsim to choose otherwise.
_os.environ.setdefault("CANDLE_NUM_THREADS", "1")
# The extension allocates with mimalloc, which reads these when it loads:
# keep freed memory in the process instead of returning it to the kernel
# after 10 ms (every tensor operation would fault its pages in again), and
# reserve (not commit) 1 GiB of address space for its arenas. The resident
# size stays at the peak of the work done.
_os.environ.setdefault("MIMALLOC_PURGE_DELAY", "-1")
_os.environ.setdefault("MIMALLOC_RESERVE_OS_MEMORY", "1GiB")

from ._core import Scenario, __version__  # noqa: E402
from ._core import available_threads as _available_threads  # noqa: E402

# candle sizes every matrix product's threads from RAYON_NUM_THREADS and,
# where it is unset, counts the physical cores by reading /proc/cpuinfo
# again for each product (5 % of an MDG replan). Setting it to the size
# rayon's pool takes anyway keeps the pool as it was and spares the reads.
_os.environ.setdefault("RAYON_NUM_THREADS", str(_available_threads()))
from .errors import (
    ActionError,
    ConfigError,
    CorruptRecordError,
    DataError,
    DecodeError,
    FormatError,
    MdgsimError,
    MdgsimIOError,
    CheckpointError,
    PolicyError,
    RoutingError,
    ScenarioFileNotFoundError,
    ScenarioIndexError,
    SchemaError,
    StateError,
    TruncatedFileError,
)
from .bench import benchmark
from .sim_agents import wosac
from .config import Builtin, EnvConfig
from .dataset import ScenarioDataset
from .ego import EgoEnv
from .infos import NOT_APPLICABLE
from .loading import FAMILIES, FORMATS, embedded, load_scenario, load_scenarios, save_scenarios
from .parallel import MdgsimParallelEnv, parallel_env
from .policy import MDGActor, MDGPolicy, MDGTraffic
from .vector import VectorEnv

def _register() -> None:
    import gymnasium

    if "mdgsim/Ego-v0" not in gymnasium.registry:
        gymnasium.register(id="mdgsim/Ego-v0", entry_point="mdgsim.ego:EgoEnv")


_register()

__all__ = [
    "benchmark",
    "wosac",
    "MDGActor",
    "MDGTraffic",
    "FAMILIES",
    "FORMATS",
    "ActionError",
    "Builtin",
    "EgoEnv",
    "EnvConfig",
    "MDGPolicy",
    "MdgsimParallelEnv",
    "VectorEnv",
    "NOT_APPLICABLE",
    "ConfigError",
    "CorruptRecordError",
    "DataError",
    "DecodeError",
    "FormatError",
    "MdgsimError",
    "MdgsimIOError",
    "CheckpointError",
    "PolicyError",
    "RoutingError",
    "Scenario",
    "ScenarioFileNotFoundError",
    "ScenarioIndexError",
    "SchemaError",
    "StateError",
    "TruncatedFileError",
    "__version__",
    "embedded",
    "load_scenario",
    "load_scenarios",
    "ScenarioDataset",
    "parallel_env",
    "save_scenarios",
]
