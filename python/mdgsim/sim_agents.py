"""``mdgsim.wosac`` (this module: ``mdgsim.sim_agents``): the Waymo Open
Sim Agents Challenge realism metrics, as the official package computes
them (in Rust, ``mdgsim_env::wosac``), of a submission file or of rollouts
simulated here.

- Score a submission: ``mdgsim.wosac("validation.tfrecord-*",
  submission="sub.binproto")``.
- Simulate and score: ``mdgsim.wosac("builtin", policy="mdg")`` runs 32
  closed-loop rollouts of 8 s for every sim agent of each scenario
  (``log``, ``constant_velocity``, ``idm``, ``mdg``, ``mdg_unguided``, ``mdg_no_reuse``,
  ``mdg_traffic`` or a checkpoint) and scores them; ``write_submission=``
  saves them as a ``SimAgentsChallengeSubmission``.

A Python policy ``f(observations) -> actions`` (or with ``act(env)``)
drives every sim agent of :func:`mdgsim.parallel_env` for 32 episodes.

A policy that reads the logged future (log replay; IDM, whose routes end
at the logged final position; MDG traffic and Python policies, whose
route guidance or observed route points follow the logged path) is not a
valid sim agent: the challenge allows only the history up to the current
step. The result says so in ``valid_sim_agent``, and the command line
marks it in its table.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import _core
from .bench import HELD_OUT_SEED, _scenario_specs
from .errors import ConfigError
from .policy import MDGPolicy

#: Sim-agent policies besides checkpoint files.
POLICIES = ("log", "constant_velocity", "idm", "mdg", "mdg_unguided", "mdg_no_reuse", "mdg_traffic")
#: Policies that read the logged future (not valid sim agents): log replay,
#: IDM (routes to the logged end) and MDG traffic (route guidance along the
#: logged path, as the benchmark's MDG background drives).
READS_LOG = ("log", "idm", "mdg_traffic")
#: The sim-agent policy of each benchmark background (``"mdg:R"``: ``"mdg_traffic:R"``).
BACKGROUND_POLICIES = {"log": "log", "idm": "idm", "mdg": "mdg_traffic"}
#: The MDG policies, which also take a replan suffix (``"mdg:40"``: every 40 steps, 0.25 Hz).
MDG_POLICIES = ("mdg", "mdg_unguided", "mdg_no_reuse", "mdg_traffic")


def _base(name: str) -> str:
    """The policy of ``name`` without its replan suffix."""
    suffix = _core.replan_suffix(name, list(MDG_POLICIES))
    return name if suffix is None else suffix[0]
#: Metrics configs by name, and the official names the results use.
CONFIGS = {"2024": "challenge_2024", "2025": "challenge_2025", "testdata": "testdata_test_config"}
#: Rollouts per scenario the challenge scores.
ROLLOUTS = 32


def _config_name(config: str) -> str:
    for short, official in CONFIGS.items():
        if config in (short, official):
            return short
    raise ConfigError(f"unknown WOSAC config {config!r}: expected one of {', '.join(CONFIGS)}")


class _PythonSimAgents:
    """A sim-agent policy written in Python: ``f(observations) -> actions``
    (dicts by agent name) or an object with ``act(env)``, called once per
    step on :func:`mdgsim.parallel_env` with every sim agent controlled."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.name = getattr(policy, "__name__", None) or type(policy).__name__

    def actions(self, env: Any, observations: dict[str, Any]) -> Any:
        if hasattr(self.policy, "act"):
            return self.policy.act(env)
        return self.policy(observations)


def _python_rows(policy: _PythonSimAgents, specs: list[tuple[str, Any]], rollouts: int, seed: int, cfg: str,
                 parts: list[bytes] | None, quiet: bool) -> list[dict[str, Any]]:
    """Rollouts of a Python policy, each an episode of a parallel env whose
    agents are every sim agent (the tracks valid at the current step), 80
    steps, nobody removed on collision, off-road or goal; episode ``r``
    is reset with seed ``seed + r``."""
    from tqdm import tqdm

    from .bench import _load_all
    from .parallel import parallel_env

    rows: list[dict[str, Any]] = []
    for scenario in tqdm(_load_all(specs), unit="scenario", disable=quiet, desc=f"wosac {policy.name}"):
        env = parallel_env(scenarios=[scenario], controlled="all_valid", background="log", horizon=80,
                           terminate_on_collision=False, terminate_on_offroad=False, terminate_on_goal=False)
        scenes = []
        for r in range(rollouts):
            observations, _ = env.reset(seed=seed + r)
            while env.agents:
                observations, *_ = env.step(policy.actions(env, observations))
            scenes.append(_core.wosac_joint_scene(env._core))
        row, proto = _core.wosac_score_joint_scenes(scenario, scenes, cfg)
        rows.append(row)
        if parts is not None:
            parts.append(proto)
        env.close()
    return rows


def _policy(spec: Any) -> tuple[str, str, Any]:
    """``(table name, core policy name, core model or None)``."""
    if isinstance(spec, MDGPolicy):
        return (spec.path.stem, spec.path.stem, spec._core)
    if not isinstance(spec, (str, os.PathLike)):
        raise ConfigError(
            f"a sim-agent policy is one of {', '.join(POLICIES)}, a checkpoint, a callable "
            f"f(observations) -> actions or an object with act(env); got {type(spec).__name__}"
        )
    text = os.fspath(spec)
    if _base(text) in MDG_POLICIES:
        return (text, text, MDGPolicy.pretrained()._core)
    if text in POLICIES:
        return (text, text, None)
    if text.endswith(".safetensors") or os.path.sep in text:
        path = Path(text)
        if not path.is_file():
            raise ConfigError(f"policy checkpoint {text!r} does not exist")
        return (path.stem, path.stem, MDGPolicy.load(path)._core)
    raise ConfigError(
        f"unknown sim-agent policy {text!r}: expected one of {', '.join(POLICIES)} (the MDG ones also as NAME:R, "
        "replanning every R simulator steps) or a checkpoint file"
    )


def _files(scenarios: Any) -> list[str]:
    specs = [scenarios] if isinstance(scenarios, (str, os.PathLike)) else list(scenarios)
    out: list[str] = []
    for spec in specs:
        text = os.fspath(spec)
        if text.split(":")[0] == "builtin":
            raise ConfigError("a submission is scored against scenario files, not built-in scenes")
        import glob

        hits = sorted(glob.glob(text)) if any(c in text for c in "*?[") else [text]
        if not hits:
            raise ConfigError(f"no scenario file matches {text!r}")
        out.extend(hits)
    if not out:
        raise ConfigError("no scenario files given")
    return out


def _items(specs: list[tuple[str, Any]]) -> list[tuple[str, Any, int]]:
    """The Rust side's scenario specs: ``("file", path, record)`` or ``("builtin", family, seed)``."""
    return [(kind, key[0], key[1]) for kind, key in specs]


def _simulate(
    items: list[tuple[str, Any, int]],
    name: str,
    core_name: str,
    model: Any,
    rollouts: int,
    seed: int,
    cfg: str,
    threads: int,
    parts: list[bytes] | None,
    quiet: bool,
) -> list[dict[str, Any]]:
    """Simulates and scores `items` in chunks (a progress bar per chunk),
    collecting each scenario's rollouts into `parts` when given."""
    from tqdm import tqdm

    chunk = (1 if model is not None else 8) * threads
    rows: list[dict[str, Any]] = []
    bar = tqdm(total=len(items), unit="scenario", disable=quiet, desc=f"wosac {name}")
    try:
        for start in range(0, len(items), chunk):
            idx = list(range(start, min(start + chunk, len(items))))
            got, protos = _core.wosac_simulate([items[k] for k in idx], idx, core_name, model, rollouts, seed, cfg, threads, parts is not None)
            rows.extend(got)
            if parts is not None:
                parts.extend(protos)
            bar.update(len(idx))
    finally:
        bar.close()
    return rows


def background_rows(specs: list[tuple[str, Any]], backgrounds: Iterable[str], *, seed: int, workers: int, config: str = "2025", quiet: bool = True) -> list[dict[str, Any]]:
    """The WOSAC rows of benchmark backgrounds on the benchmark's scenario
    `specs`: one per background, its sim-agent policy, whether that is a
    valid sim agent, the scenario count and the aggregate buckets."""
    cfg = _config_name(config)
    out = []
    for b in backgrounds:
        replan = _core.replan_suffix(b, ["mdg"])
        policy = BACKGROUND_POLICIES[b] if replan is None else f"{BACKGROUND_POLICIES[replan[0]]}:{replan[1]}"
        name, core_name, model = _policy(policy)
        rows = _simulate(_items(list(specs)), name, core_name, model, ROLLOUTS, seed, cfg, workers, None, quiet)
        agg = _core.wosac_aggregate([r["metrics"] for r in rows], cfg)
        out.append({"background": b, "policy": policy, "valid_sim_agent": _base(core_name) not in READS_LOG, "scenarios": len(rows),
                    "config": CONFIGS[cfg], **agg["bucketed"]})
    return out


def wosac(
    scenarios: Any,
    *,
    submission: str | os.PathLike[str] | None = None,
    policy: Any = None,
    rollouts: int = ROLLOUTS,
    config: str = "2025",
    first_seed: int = HELD_OUT_SEED,
    scenes: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    write_submission: str | os.PathLike[str] | None = None,
    json_path: str | os.PathLike[str] | None = None,
    quiet: bool = True,
) -> dict[str, Any]:
    """The WOSAC metrics of a ``submission`` file against ``scenarios``
    (WOMD files or globs), or of ``rollouts`` simulated with ``policy`` on
    ``scenarios`` (files, globs, ``"builtin"`` or ``"builtin:FAMILY,..."``
    with ``scenes`` seeds from ``first_seed``).

    ``config``: ``"2024"``, ``"2025"`` or ``"testdata"``. Returns
    ``{"config", "policy", "valid_sim_agent", "scenario_id", "metrics",
    "bucketed", "scenarios"}``: ``metrics`` and ``bucketed`` (official
    field names) are the dataset aggregate (the plain mean over scenarios,
    the scenario's own for one, whose id is then ``scenario_id``);
    ``scenarios`` holds each scenario's ``{"scenario_id", "metrics",
    "bucketed"}``. ``json_path`` writes the result as JSON.
    """
    cfg = _config_name(config)
    if (submission is None) == (policy is None):
        raise ConfigError("give either submission= (a file to score) or policy= (rollouts to simulate)")
    threads = workers if workers is not None else (os.cpu_count() or 1)
    if not isinstance(threads, int) or not 1 <= threads <= 1024:
        raise ConfigError(f"workers must be an integer in [1, 1024], got {workers!r}")
    parts: list[bytes] = []
    if submission is not None:
        if write_submission is not None:
            raise ConfigError("write_submission= goes with policy=, not with a submission to score")
        files = _files(scenarios)
        name, valid = Path(submission).stem, None
        rows = _core.wosac_score(files, os.fspath(submission), cfg)
    else:
        if not isinstance(rollouts, int) or not 1 <= rollouts <= 1024:
            raise ConfigError(f"rollouts must be an integer in [1, 1024], got {rollouts!r}")
        if rollouts != ROLLOUTS:
            raise ConfigError(f"the metrics score {ROLLOUTS} rollouts per scenario, got rollouts={rollouts}")
        keep = parts if write_submission is not None else None
        specs = _scenario_specs(scenarios, first_seed, scenes)
        if not isinstance(policy, (str, os.PathLike, MDGPolicy)) and (callable(policy) or hasattr(policy, "act")):
            py = _PythonSimAgents(policy)
            name = py.name
            # Its observations hold route points built from the logged path.
            valid = False
            rows = _python_rows(py, specs, rollouts, seed, cfg, keep, quiet)
        else:
            name, core_name, model = _policy(policy)
            valid = _base(core_name) not in READS_LOG
            rows = _simulate(_items(specs), name, core_name, model, rollouts, seed, cfg, threads, keep, quiet)
        if write_submission is not None:
            _core.wosac_write_submission(os.fspath(write_submission), parts, name, valid)
    agg = _core.wosac_aggregate([r["metrics"] for r in rows], cfg)
    result: dict[str, Any] = {
        "config": CONFIGS[cfg],
        "policy": name,
        "valid_sim_agent": valid,
        "scenario_id": rows[0]["scenario_id"] if len(rows) == 1 else None,
        "metrics": agg["metrics"],
        "bucketed": agg["bucketed"],
        "scenarios": rows,
    }
    if len(rows) == 1:
        result["metrics"]["scenario_id"] = rows[0]["scenario_id"]
    if json_path is not None:
        Path(json_path).write_text(json.dumps(result, indent=1))
    return result


def markdown_table(results: Iterable[dict[str, Any]]) -> str:
    """A Markdown table of results (one row each): meta-metric, buckets,
    minADE and the rates; policies that read the logged future marked."""
    head = "| policy | valid sim agent | scenarios | meta-metric | kinematic | interactive | map-based | minADE (m) | collision | off-road | red light |"
    lines = [head, "|" + "---|" * 11]
    for r in results:
        b = r["bucketed"]
        valid = {True: "yes", False: "**no** (reads the logged future)", None: "(submission)"}[r["valid_sim_agent"]]
        lines.append(
            f"| {r['policy']} | {valid} | {len(r['scenarios'])} | {b['realism_meta_metric']:.4f} | {b['kinematic_metrics']:.4f} "
            f"| {b['interactive_metrics']:.4f} | {b['map_based_metrics']:.4f} | {b['min_ade']:.3f} "
            f"| {b['simulated_collision_rate']:.3f} | {b['simulated_offroad_rate']:.3f} | {b['simulated_traffic_light_violation_rate']:.3f} |"
        )
    return "\n".join(lines)
