"""``mdgsim.benchmark``: planners for the ego against log (non-reactive),
IDM and MDG (reactive) traffic, scored by nuPlan's closed-loop rules.

The simulation and scoring run in Rust (``mdgsim_policy::bench``), a chunk
of scenarios per call with the GIL released and rayon over ``workers``
threads; this module resolves the scenario set, streams each chunk's rows
to ``out/scenarios.jsonl`` (so an interrupted run keeps what it finished
and ``resume=True`` continues it), shards chunks over a Ray cluster when
asked, and writes ``results.json``, ``scenarios.csv`` and the plots.

Every row depends only on its scenario, its index in the set and the
seed: the same seed gives the same results on any number of workers,
locally or on Ray.
"""

from __future__ import annotations

import csv
import glob
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .loading import FAMILIES
from .errors import ConfigError, MdgsimError
from .dataset import ScenarioDataset
from .loading import embedded
from .policy import MDGPolicy, traffic_named

#: Planner names besides checkpoint files and Python planners.
PLANNERS = ("log", "constant_velocity", "idm", "mdg")
#: Background names (besides ``"mdg:R"``, MDG replanning every R steps).
BACKGROUNDS = ("log", "idm", "mdg")
#: First built-in seed of a benchmark (past the training seeds).
HELD_OUT_SEED = 1_000_000
#: Built-in scenes per run unless told.
DEFAULT_SCENES = 30
#: Planners that read the logged future beyond the route and goal nuPlan gives.
READS_LOG = ("log",)
#: Columns of ``scenarios.csv``, in order.
ROW_KEYS = (
    "index", "scenario_id", "ego_id", "planner", "background", "cls",
    "no_at_fault_collisions", "drivable_area_compliance", "driving_direction_compliance",
    "ego_is_making_progress", "ego_progress_along_expert_route", "time_to_collision_within_bound",
    "speed_limit_compliance", "ego_is_comfortable", "ego_collision", "ego_at_fault_collision",
    "ego_offroad", "min_ttc_s", "ade_m", "background_agent_steps", "background_collisions",
    "background_offroad_steps", "background_offroad", "agent_steps",
)


class _PythonPlanner:
    """A planner written in Python: ``f(observation) -> action`` or an
    object with ``act(env)``, run through ``mdgsim/Ego-v0``."""

    def __init__(self, planner: Any) -> None:
        self.planner = planner
        self.name = getattr(planner, "__name__", None) or type(planner).__name__

    def act(self, env: Any, observation: np.ndarray) -> Any:
        if hasattr(self.planner, "act"):
            return self.planner.act(env)
        return self.planner(observation)


def _planner(spec: Any) -> tuple[str, Any]:
    """``(name, core policy or None)`` of a Rust-run planner, or a
    :class:`_PythonPlanner`."""
    if isinstance(spec, str):
        if spec == "mdg":
            return ("mdg", MDGPolicy.pretrained()._core)
        if spec in PLANNERS:
            return (spec, None)
        if spec.endswith(".safetensors") or os.path.sep in spec:
            path = Path(spec)
            if not path.is_file():
                raise ConfigError(f"planner checkpoint {spec!r} does not exist")
            return (path.stem, MDGPolicy.load(path)._core)
        raise ConfigError(f"unknown planner {spec!r}: expected one of {', '.join(PLANNERS)}, a checkpoint file or a Python planner")
    if isinstance(spec, MDGPolicy):
        return (spec.path.stem, spec._core)
    if callable(spec) or hasattr(spec, "act"):
        return _PythonPlanner(spec)  # type: ignore[return-value]
    raise ConfigError(f"a planner is a name, a checkpoint path, a callable or an object with act(env); got {type(spec).__name__}")


def _background(spec: Any) -> tuple[str, Any]:
    # Checks an "mdg:R" background's R against the model's horizon.
    traffic = traffic_named(spec) if isinstance(spec, str) else None
    if traffic is not None:
        return (spec, traffic.policy._core)
    if spec not in BACKGROUNDS:
        raise ConfigError(
            f"unknown background {spec!r}: expected one of {', '.join(BACKGROUNDS)} "
            "or mdg:R (MDG replanning every R simulator steps, e.g. mdg:40 at 0.25 Hz)"
        )
    return (spec, None)


def _scenario_specs(scenarios: Any, first_seed: int, scenes: int | None) -> list[tuple[str, Any]]:
    """The set as ``(kind, key)`` specs: ``("builtin", (family, seed))`` or
    ``("file", (path, record))``; cheap to send to Ray workers."""
    specs = [scenarios] if isinstance(scenarios, (str, os.PathLike)) else list(scenarios)
    if not specs:
        raise ConfigError("the benchmark's scenario set is empty")
    out: list[tuple[str, Any]] = []
    for spec in specs:
        text = os.fspath(spec)
        if text.split(":")[0] == "builtin":
            parts = text.split(":", 1)
            families = [f for f in parts[1].split(",") if f] if len(parts) == 2 else list(FAMILIES)
            for f in families:
                if f not in FAMILIES:
                    raise ConfigError(f"unknown built-in family {f!r}: expected {', '.join(FAMILIES)}")
            n = DEFAULT_SCENES if scenes is None else scenes
            out.extend(("builtin", (families[k % len(families)], first_seed + k // len(families))) for k in range(n))
            continue
        hits = sorted(glob.glob(text)) if any(c in text for c in "*?[") else [text]
        if not hits:
            raise ConfigError(f"no scenario file matches {text!r}")
        for path in hits:
            # Counted from the shard's record index: no scenario is decoded.
            for r in range(len(ScenarioDataset(path, prefetch=0))):
                if scenes is not None and len(out) >= scenes:
                    break
                out.append(("file", (path, r)))
    if scenes is not None:
        if scenes <= 0:
            raise ConfigError(f"scenes must be positive, got {scenes}")
        out = out[:scenes]
    if not out:
        raise ConfigError("the benchmark's scenario set is empty")
    return out


def _load_all(specs: Sequence[tuple[str, Any]], builtin_as_spec: bool = False) -> list[Any]:
    """The scenarios of `specs`, each file read once, up to its last record
    needed; built-in ones as `(family, seed)` for Rust to generate in
    parallel when `builtin_as_spec`."""
    out: list[Any] = [None] * len(specs)
    wanted: dict[str, dict[int, list[int]]] = {}
    for k, (kind, key) in enumerate(specs):
        if kind == "builtin":
            out[k] = (key[0], key[1]) if builtin_as_spec else embedded(key[0], key[1])
        else:
            wanted.setdefault(key[0], {}).setdefault(key[1], []).append(k)
    for path, records in wanted.items():
        ds = ScenarioDataset(path, prefetch=0)
        missing = [r for r in records if r >= len(ds)]
        if missing:
            raise ConfigError(f"{path}: no scenario {missing[0]} (the file changed since the set was listed)")
        for r, ks in records.items():
            scenario = ds[r]
            for k in ks:
                out[k] = scenario
    return out


def _run_chunk(
    specs: Sequence[tuple[str, Any]],
    indices: Sequence[int],
    planners: Sequence[tuple[str, Any]],
    backgrounds: Sequence[tuple[str, Any]],
    ego: Sequence[str],
    horizon: int | None,
    seed: int,
    threads: int,
) -> list[dict[str, Any]]:
    """Rows of one chunk (Rust planners), in index, planner, background order."""
    scenes = _load_all(specs, builtin_as_spec=True)
    rows: list[dict[str, Any]] = _core.bench_run(scenes, list(indices), list(planners), list(backgrounds), list(ego), horizon, seed, threads)
    return rows


def _run_python(
    planner: _PythonPlanner, scenario: Any, index: int, background: str, horizon: int | None, seed: int
) -> list[dict[str, Any]]:
    """One scenario with a Python planner driving the SDC through ``Ego-v0``
    (MDG traffic seeded by the run's seed and the scenario's index)."""
    from .ego import EgoEnv

    env = EgoEnv(
        scenarios=[scenario],
        background=traffic_named(background, seed=(seed * 1_000_003 + index) % 2**63) or background,
        horizon=horizon,
        terminate_on_collision=False,
        terminate_on_offroad=False,
        terminate_on_goal=False,
    )
    obs, _ = env.reset(seed=index)
    done = False
    while not done:
        try:
            action = planner.act(env, obs)
        except MdgsimError:
            raise
        except Exception as e:
            raise ConfigError(f"planner {planner.name} raised {type(e).__name__}: {e} (scenario {index})") from e
        a = np.asarray(action, dtype=np.float32)
        if a.shape != env.action_space.shape:
            raise ConfigError(
                f"planner {planner.name} returned an action of shape {a.shape}, expected {env.action_space.shape} (scenario {index})"
            )
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"planner {planner.name} returned a non-finite action {a.tolist()} (scenario {index})")
        obs, _, terminated, truncated, _ = env.step(a)
        done = terminated or truncated
    core = env.unwrapped._core
    return [_core.bench_row(core, 0, index, planner.name, background)]


def _summaries(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = _core.bench_summarise(rows)
    for s in out:
        s["reads_logged_future"] = s["planner"] in READS_LOG
    return out


def markdown_table(summaries: Sequence[dict[str, Any]]) -> str:
    """Planners as rows, CLS-NR (log background) and CLS-R (each reactive
    background) side by side, then the log-background components."""
    planners: list[str] = []
    backgrounds: list[str] = []
    for s in summaries:
        if s["planner"] not in planners:
            planners.append(s["planner"])
        if s["background"] not in backgrounds:
            backgrounds.append(s["background"])
    find = {(s["planner"], s["background"]): s for s in summaries}
    head = ["planner"] + [("CLS-NR (log)" if b == "log" else f"CLS-R ({b})") for b in backgrounds]
    comps = [
        ("no_at_fault_collisions", "no coll."), ("drivable_area_compliance", "drivable"),
        ("driving_direction_compliance", "direction"), ("ego_is_making_progress", "making prog."),
        ("ego_progress_along_expert_route", "progress"), ("time_to_collision_within_bound", "TTC"),
        ("speed_limit_compliance", "speed"), ("ego_is_comfortable", "comfort"),
    ]
    base = "log" if "log" in backgrounds else backgrounds[0]
    head += [f"{label} ({base})" for _, label in comps] + ["coll. %", "at-fault %", "off-road %", "ADE m"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in planners:
        mark = " *" if p in READS_LOG else ""
        cells = [p + mark]
        for b in backgrounds:
            s = find.get((p, b))
            cells.append("" if s is None else f"{100 * s['cls']:.1f} ± {100 * s['cls_ci95']:.1f}")
        s = find.get((p, base))
        if s is None:
            cells += [""] * (len(comps) + 4)
        else:
            cells += [f"{s[k]:.3f}" for k, _ in comps]
            cells += [f"{100 * s['ego_collision_rate']:.1f}", f"{100 * s['ego_at_fault_collision_rate']:.1f}",
                      f"{100 * s['ego_offroad_rate']:.1f}", f"{s['ade']:.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("CLS x 100, mean ± 95 % CI over scenarios; * reads the logged future (log replay).")
    return "\n".join(lines)


def _config(planners: list[Any], backgrounds: list[str], specs: list[tuple[str, Any]], horizon: int | None, seed: int, ego: Sequence[str]) -> dict[str, Any]:
    names = [p.name if isinstance(p, _PythonPlanner) else p[0] for p in planners]
    return {
        "planners": names,
        "backgrounds": backgrounds,
        "scenarios": [[k, list(v) if isinstance(v, tuple) else v] for k, v in specs],
        "horizon_steps": horizon,
        "seed": seed,
        "ego": list(ego),
    }


def benchmark(
    planners: Iterable[Any] = PLANNERS,
    backgrounds: Iterable[str] = BACKGROUNDS,
    scenarios: Any = "builtin",
    *,
    first_seed: int = HELD_OUT_SEED,
    scenes: int | None = None,
    horizon_s: float | None = None,
    workers: int | None = None,
    ray: bool | str | None = None,
    seed: int = 0,
    ego: Sequence[str] = ("sdc",),
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    quiet: bool = True,
    per_scenario: bool = False,
    chunk: int | None = None,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    wosac: bool | int = False,
) -> Any:
    """Runs every planner against every background on a scenario set and
    scores the ego by nuPlan's closed-loop rules.

    - ``planners``: ``"log"``, ``"constant_velocity"``, ``"idm"``,
      ``"mdg"`` (the shipped model, 1 Hz with reuse, guided along the
      expert's route to the mission goal), a ``.safetensors`` checkpoint,
      an :class:`MDGPolicy`, or a Python planner: ``f(observation) ->
      action`` or an object with ``act(env)``, called once per step on
      ``mdgsim/Ego-v0`` (its observation and action spaces).
    - ``backgrounds``: ``"log"`` (non-reactive), ``"idm"``, ``"mdg"``
      (reactive; :class:`MDGTraffic` with its defaults, 1 Hz) or
      ``"mdg:R"`` (the same replanning every R simulator steps, e.g.
      ``"mdg:40"`` at 0.25 Hz).
    - ``scenarios``: ``"builtin"`` or ``"builtin:FAMILY,..."`` (``scenes``
      seeds from ``first_seed``, families cycled), WOMD TFRecord or
      GPUDrive / Nocturne JSON files or globs, or a list of those.
    - ``horizon_s``: seconds to simulate (the log's when ``None``).
    - ``workers``: threads (default: every core); ``ray``: ``True`` or a
      cluster address shards chunks over Ray tasks (``pip install
      mdgsim[ray]``), with results identical to a local run.
    - ``out``: a folder for ``scenarios.jsonl`` (streamed), ``results.json``,
      ``scenarios.csv`` and ``cls.png``, ``components.png``,
      ``cls_hist.png``; ``resume=True`` continues an interrupted run there.

    - ``wosac``: also score each background as Sim Agents (WOSAC 2025,
      32 rollouts of every sim agent; :func:`mdgsim.wosac`) on the set's
      scenarios (``True``) or its first ``wosac`` ones: each summary gains
      its background's ``wosac_policy``, ``wosac_valid_sim_agent``,
      ``wosac_scenarios``, ``wosac_realism_meta_metric``, the three buckets
      (``wosac_kinematic_metrics``, ...) and ``wosac_min_ade``;
      ``results.json`` a ``wosac`` list, one row per background.

    Returns one summary per (planner, background) (a pandas DataFrame when
    pandas is installed), or the per-scenario rows with ``per_scenario=True``.
    """
    planner_specs = [_planner(p) for p in planners]
    if not planner_specs:
        raise ConfigError("a benchmark needs at least one planner")
    bg_names = list(backgrounds)
    bg_specs = [_background(b) for b in bg_names]
    if not bg_specs:
        raise ConfigError("a benchmark needs at least one background")
    horizon = None
    if horizon_s is not None:
        if not (isinstance(horizon_s, (int, float)) and math.isfinite(horizon_s) and 0 < horizon_s <= 3600):
            raise ConfigError(f"horizon_s must be a finite number of seconds in (0, 3600], got {horizon_s!r}")
        horizon = max(1, round(horizon_s * 10))
    threads = workers if workers is not None else (os.cpu_count() or 1)
    if not isinstance(threads, int) or not 1 <= threads <= 1024:
        raise ConfigError(f"workers must be an integer in [1, 1024], got {workers!r}")
    specs = _scenario_specs(scenarios, first_seed, scenes)
    rust_planners = [p for p in planner_specs if not isinstance(p, _PythonPlanner)]
    py_planners = [p for p in planner_specs if isinstance(p, _PythonPlanner)]
    if py_planners and list(ego) != ["sdc"]:
        raise ConfigError(f"Python planners drive the SDC (through mdgsim/Ego-v0); ego={list(ego)!r} needs Rust planners")
    config = _config(planner_specs, bg_names, specs, horizon, seed, ego)
    if wosac is not False and (isinstance(wosac, bool) is False and (not isinstance(wosac, int) or wosac < 1)):
        raise ConfigError(f"wosac must be True, False or a positive number of scenarios, got {wosac!r}")

    rows: list[dict[str, Any]] = []
    done: set[int] = set()
    stream = None
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        cfg_path, jsonl = folder / "config.json", folder / "scenarios.jsonl"
        if resume and cfg_path.exists():
            old = json.loads(cfg_path.read_text())
            if old != json.loads(json.dumps(config)):
                raise ConfigError(f"{cfg_path}: the run there has another configuration; resume needs the same planners, backgrounds, scenarios, horizon, seed and ego")
            if jsonl.exists():
                for line in jsonl.read_text().splitlines():
                    if line.strip():
                        rows.append(json.loads(line))
            per_index: dict[int, int] = {}
            for r in rows:
                per_index[r["index"]] = per_index.get(r["index"], 0) + 1
            want = len(planner_specs) * len(bg_specs)
            done = {i for i, n in per_index.items() if n >= want}
            rows = [r for r in rows if r["index"] in done]
        elif not resume and jsonl.exists():
            jsonl.unlink()
        cfg_path.write_text(json.dumps(config, indent=1))
        with open(jsonl, "w") as f:
            for r in rows:
                f.write(json.dumps(r) + "\n")
        stream = open(jsonl, "a")

    todo = [k for k in range(len(specs)) if k not in done]
    # Chunks of about a second of work: MDG runs take seconds, the others milliseconds.
    learned = any(p[0] != "log" and p[0] not in PLANNERS[:3] for p in rust_planners) or any(model is not None for _, model in bg_specs)
    if chunk is None:
        chunk = (2 if learned else 16) * threads
    elif not isinstance(chunk, int) or chunk < 1:
        raise ConfigError(f"chunk must be a positive number of scenarios, got {chunk!r}")
    chunks = [todo[i:i + chunk] for i in range(0, len(todo), chunk)]

    from tqdm import tqdm

    bar = tqdm(total=len(specs), initial=len(done), unit="scenario", disable=quiet, desc="bench")

    def emit(idx: list[int], new: list[dict[str, Any]]) -> None:
        new.sort(key=lambda r: (r["index"],))
        rows.extend(new)
        if stream is not None:
            for r in new:
                stream.write(json.dumps(r) + "\n")
            stream.flush()
        if on_rows is not None:
            on_rows(new)
        bar.update(len(idx))

    def python_rows(idx: list[int]) -> list[dict[str, Any]]:
        got: list[dict[str, Any]] = []
        if not py_planners:
            return got
        for k, scenario in zip(idx, _load_all([specs[k] for k in idx])):
            for p in py_planners:
                for b in bg_names:
                    got.extend(_run_python(p, scenario, k, b, horizon, seed))
        return got

    try:
        if ray:
            try:
                import ray as ray_mod
            except ImportError:
                raise ConfigError("ray=... needs Ray: pip install 'mdgsim[ray]'") from None
            if not ray_mod.is_initialized():
                ray_mod.init(address=None if ray is True else str(ray), ignore_reinit_error=True, log_to_driver=False)
            remote = ray_mod.remote(_run_chunk)
            futures = [
                (idx, remote.remote([specs[k] for k in idx], idx, rust_planners, bg_specs, list(ego), horizon, seed, threads) if rust_planners else None)
                for idx in chunks
            ]
            for idx, fut in futures:
                got = ray_mod.get(fut) if fut is not None else []
                emit(idx, got + python_rows(idx))
        else:
            for idx in chunks:
                got = _run_chunk([specs[k] for k in idx], idx, rust_planners, bg_specs, list(ego), horizon, seed, threads) if rust_planners else []
                emit(idx, got + python_rows(idx))
    finally:
        bar.close()
        if stream is not None:
            stream.close()

    order = {name: i for i, name in enumerate(config["planners"])}
    border = {name: i for i, name in enumerate(bg_names)}
    rows.sort(key=lambda r: (r["index"], order.get(r["planner"], 0), border.get(r["background"], 0), r["ego_id"]))
    summaries = _summaries(rows)
    results: dict[str, Any] = {"config": config, "rows": summaries}
    if wosac:
        from .sim_agents import background_rows

        n = len(specs) if wosac is True else min(int(wosac), len(specs))
        scored = background_rows(specs[:n], bg_names, seed=seed, workers=threads, quiet=quiet)
        by_bg = {w["background"]: w for w in scored}
        for s_ in summaries:
            w = by_bg[s_["background"]]
            for k in ("realism_meta_metric", "kinematic_metrics", "interactive_metrics", "map_based_metrics", "min_ade", "valid_sim_agent", "scenarios", "policy"):
                s_[f"wosac_{k}"] = w[k]
        results["wosac"] = scored
    if out is not None:
        folder = Path(out)
        (folder / "results.json").write_text(json.dumps(results, indent=1))
        with open(folder / "scenarios.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(ROW_KEYS))
            w.writeheader()
            for r in rows:
                w.writerow({k: r[k] for k in ROW_KEYS})
        _core.bench_plots(str(folder), rows)
    result = rows if per_scenario else summaries
    try:
        import pandas as pd
    except ImportError:
        return result
    return pd.DataFrame(result)
