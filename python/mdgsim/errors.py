"""The exception tree of mdgsim: every error it raises derives from :class:`MdgsimError`.

Errors raised while reading data carry attributes that locate the problem:
``file``, and where they apply ``record`` (0-based record index), ``field``
(a path such as ``objects[3].heading``) and ``crc`` (which check failed).
"""

from __future__ import annotations

import errno


class MdgsimError(Exception):
    """Base class of every exception mdgsim raises.

    Keyword arguments become attributes of the exception (``file``,
    ``record``, ``field``, ...), so that code can act on them without
    parsing the message.
    """

    def __init__(self, message: str = "", **context: object) -> None:
        super().__init__(message)
        self.message = message
        for key, value in context.items():
            setattr(self, key, value)

    def __str__(self) -> str:
        return self.message


class ConfigError(MdgsimError, ValueError):
    """An argument or configuration value is unknown or out of range."""


class ScenarioFileNotFoundError(MdgsimError, FileNotFoundError):
    """A scenario file does not exist (``filename`` holds the path)."""

    def __init__(self, message: str = "", **context: object) -> None:
        super().__init__(message, **context)
        self.errno = errno.ENOENT


class MdgsimIOError(MdgsimError, OSError):
    """The operating system refused to read or write a file."""


class DataError(MdgsimError, ValueError):
    """Input data is malformed; subclasses say how."""


class FormatError(DataError):
    """The file is not in the format it was read as (not a TFRecord file, broken gzip, JSON syntax, unknown extension)."""


class CorruptRecordError(DataError):
    """A TFRecord record failed its length or payload CRC-32C check (``record``, ``crc``)."""


class TruncatedFileError(DataError):
    """The file ends inside a record (``record``)."""


class DecodeError(DataError):
    """A record's payload is not a decodable WOMD ``Scenario`` protobuf (``record``)."""


class SchemaError(DataError):
    """Well-formed input that does not describe a valid scenario: missing key, wrong type, bad index (``field``)."""


class ActionError(MdgsimError, ValueError):
    """An action that cannot be applied (``agent``): wrong shape, not finite, for an agent that is not live or not externally driven."""


class RoutingError(MdgsimError):
    """IDM or a goal needs a lane graph the scenario lacks (``scenario``)."""


class StateError(MdgsimError, RuntimeError):
    """A call made in the wrong state, e.g. stepping a finished episode."""


class PolicyError(MdgsimError):
    """A policy failed to plan, or the model failed to run."""


class CheckpointError(MdgsimError, ValueError):
    """A model checkpoint cannot be read or does not fit the model (``file``
    names it; the message names the tensor)."""


class ScenarioIndexError(MdgsimError, IndexError):
    """The file holds fewer scenarios than the index asked for (``index``, ``available``)."""


__all__ = [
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
    "ScenarioFileNotFoundError",
    "ScenarioIndexError",
    "SchemaError",
    "StateError",
    "TruncatedFileError",
]
