"""Shared fixtures: the real WOMD / GPUDrive files in ../shared/data (skipped with a clear message when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# MDGSIM_SHARED_DATA moves (or, pointed at a missing folder, hides) the data:
# .ci/run reruns the suite with it hidden, as in a user's fresh clone.
SHARED_DATA = Path(os.environ.get("MDGSIM_SHARED_DATA") or Path(__file__).resolve().parents[1].parent / "shared" / "data")
WOMD = SHARED_DATA / "womd" / "motion_data_one_scenario.tfrecord"
GPUDRIVE = SHARED_DATA / "gpudrive" / "tfrecord-00000-of-01000_4.json"


def _require(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"fixture {path} is absent (../shared/data not present in this checkout)")
    return path


@pytest.fixture
def womd_path() -> Path:
    return _require(WOMD)


@pytest.fixture
def gpudrive_path() -> Path:
    return _require(GPUDRIVE)


def masked_crc32c(data: bytes) -> int:
    """TFRecord's masked CRC-32C, written independently of the Rust code under test."""
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 if crc & 1 else 0)
    crc ^= 0xFFFFFFFF
    return ((((crc >> 15) | (crc << 17)) & 0xFFFFFFFF) + 0xA282EAD8) & 0xFFFFFFFF


def tfrecord(payloads: list[bytes]) -> bytes:
    """Frames payloads as TFRecord records."""
    out = bytearray()
    for p in payloads:
        length = len(p).to_bytes(8, "little")
        out += length + masked_crc32c(length).to_bytes(4, "little") + p + masked_crc32c(p).to_bytes(4, "little")
    return bytes(out)
