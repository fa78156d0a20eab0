"""The README's quickstart runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_quickstart_rollout_runs():
    text = README.read_text()
    section = text.split("## Quickstart", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    scope: dict = {}
    exec(compile(code, "README quickstart", "exec"), scope)
    env = scope["env"]
    assert env.agents == [] and scope["rewards"], "the rollout ran to the end of an episode"


def test_mdg_snippet_runs():
    text = README.read_text()
    section = text.split("## MDG: sampling", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    scope: dict = {}
    exec(compile(code, "README MDG", "exec"), scope)
    traj, ids = scope["traj"], scope["ids"]
    assert traj.shape[0] == 4 and traj.shape[2:] == (80, 3) and len(ids) == traj.shape[1]
