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


def test_benchmark_snippet_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scope = _run_first_python_block("## Benchmark a planner")
    table = scope["table"]
    rows = table.to_dict("records") if hasattr(table, "to_dict") else table
    assert len(rows) == 12 and {r["planner"] for r in rows} == {"log", "idm", "mdg", "cautious"}
    assert (tmp_path / "bench" / "cls.png").exists()


def test_wosac_snippet_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scope = _run_first_python_block("## Sim Agents realism")
    sim, m = scope["sim"], scope["m"]
    assert m["metrics"] == sim["metrics"] and len(m["scenarios"]) == 2
    assert 0.0 < m["bucketed"]["realism_meta_metric"] < 1.0
