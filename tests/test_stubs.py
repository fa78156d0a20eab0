"""The type stubs in python/mdgsim/_core.pyi match the native module."""

from __future__ import annotations

import subprocess
import sys


def test_stubtest_passes():
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "mdgsim._core"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout + out.stderr
