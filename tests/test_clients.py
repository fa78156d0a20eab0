"""The heavy RL clients, each through its script in examples/ (RLlib PPO,
TorchRL, SuperSuit + SB3, SB3 on Ego-v0, Gymnasium's async vector env);
each runs where its packages are installed and is skipped with a message
otherwise (CI does not install torch or ray)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

CLIENTS = [
    ("gymnasium_async", (), "make_vec async: observations (2, 375)"),
    ("sb3_ego", ("stable_baselines3",), "SB3 PPO on Ego-v0: 512 steps trained"),
    ("supersuit_sb3", ("supersuit", "stable_baselines3"), "SuperSuit + SB3 PPO: trained 2048 agent-steps on 8 rows"),
    ("torchrl_rollout", ("torchrl",), "rollout over episode ends"),
    ("rllib_ppo", ("ray",), "iteration 2:"),
]


@pytest.mark.parametrize("script, packages, expected", CLIENTS, ids=[c[0] for c in CLIENTS])
def test_client_example_runs(script: str, packages: tuple[str, ...], expected: str) -> None:
    missing = [p for p in packages if importlib.util.find_spec(p) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed: pip install {' '.join(missing)} to run examples/{script}.py")
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / f"{script}.py")], capture_output=True, text=True, timeout=900
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert expected in out.stdout, out.stdout[-3000:]
