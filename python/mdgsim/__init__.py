"""mdgsim: a fast Rust traffic simulator for driving research.

Load real driving logs (Waymo Open Motion Dataset TFRecord files, GPUDrive
and Nocturne JSON) as :class:`Scenario` objects::

    import mdgsim
    for scenario in mdgsim.load_scenarios("training.tfrecord-00000-of-01000"):
        print(scenario.summary())
"""

from __future__ import annotations

from ._core import Scenario, __version__
from .errors import (
    ActionError,
    ConfigError,
    CorruptRecordError,
    DataError,
    DecodeError,
    FormatError,
    MdgsimError,
    MdgsimIOError,
    PolicyError,
    RoutingError,
    ScenarioFileNotFoundError,
    ScenarioIndexError,
    SchemaError,
    StateError,
    TruncatedFileError,
)
from .loading import FAMILIES, FORMATS, embedded, load_scenario, load_scenarios, save_scenarios

__all__ = [
    "FAMILIES",
    "FORMATS",
    "ActionError",
    "ConfigError",
    "CorruptRecordError",
    "DataError",
    "DecodeError",
    "FormatError",
    "MdgsimError",
    "MdgsimIOError",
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
    "save_scenarios",
]
