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
    ConfigError,
    CorruptRecordError,
    DataError,
    DecodeError,
    FormatError,
    MdgsimError,
    MdgsimIOError,
    ScenarioFileNotFoundError,
    ScenarioIndexError,
    SchemaError,
    TruncatedFileError,
)
from .loading import FORMATS, load_scenario, load_scenarios, save_scenarios

__all__ = [
    "FORMATS",
    "ConfigError",
    "CorruptRecordError",
    "DataError",
    "DecodeError",
    "FormatError",
    "MdgsimError",
    "MdgsimIOError",
    "Scenario",
    "ScenarioFileNotFoundError",
    "ScenarioIndexError",
    "SchemaError",
    "TruncatedFileError",
    "__version__",
    "load_scenario",
    "load_scenarios",
    "save_scenarios",
]
