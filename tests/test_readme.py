"""The README's quickstart runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _run_first_python_block(heading: str) -> dict:
    """Runs the first ``python`` block after ``heading``; returns its globals."""
    section = README.read_text().split(heading, 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    scope: dict = {}
    exec(compile(code, f"README {heading}", "exec"), scope)
    return scope


def test_quickstart_rollout_runs():
    scope = _run_first_python_block("## Quickstart")
    env = scope["env"]
    assert env.agents == [] and scope["rewards"], "the rollout ran to the end of an episode"


def test_mdg_snippet_runs():
    scope = _run_first_python_block("## MDG: sampling")
    traj, ids = scope["traj"], scope["ids"]
    assert traj.shape[0] == 4 and traj.shape[2:] == (80, 3) and len(ids) == traj.shape[1]
