"""``mdgsim.benchmark`` / ``mdgsim bench``: every planner against every
background, Python planners, determinism across workers, streaming and
resume, Ray, and clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import mdgsim
from mdgsim.bench import ROW_KEYS

SMALL = dict(scenes=3, horizon_s=2.0, quiet=True)


def rows(**kw):
    return mdgsim.benchmark(per_scenario=True, **{**SMALL, **kw})


def as_list(result):
    return result.to_dict("records") if hasattr(result, "to_dict") else result


def test_every_planner_runs_against_every_background():
    got = as_list(rows(workers=2))
    assert len(got) == 3 * 4 * 3
    for r in got:
        assert set(ROW_KEYS) <= set(r)
        assert 0.0 <= r["cls"] <= 1.0
        if r["planner"] == "log" and r["background"] == "log":
            assert r["ade_m"] == 0.0 and not r["ego_collision"]
    summaries = as_list(mdgsim.benchmark(**SMALL, workers=2))
    assert len(summaries) == 12
    for s in summaries:
        for key in ("planner", "background", "scenarios", "cls", "cls_ci95", "ego_collision_rate",
                    "ego_at_fault_collision_rate", "ego_offroad_rate", "progress", "ade",
                    "background_collision_rate", "background_offroad_rate"):
            assert key in s
        assert s["reads_logged_future"] == (s["planner"] == "log")


def test_results_do_not_depend_on_the_number_of_workers():
    kw = dict(planners=["idm", "mdg"], backgrounds=["log", "mdg"], seed=7)
    assert as_list(rows(workers=1, **kw)) == as_list(rows(workers=2, **kw))


def test_a_python_planner_gets_observations_and_its_actions_are_applied():
    env = mdgsim.EgoEnv()
    shape = env.observation_space.shape
    seen = []

    def brake(observation):
        seen.append(observation.shape)
        return np.array([-1.0, 0.0], dtype=np.float32)

    class Straight:
        def act(self, env):
            return np.zeros(env.action_space.shape, dtype=np.float32)

    got = as_list(rows(planners=["log", brake, Straight()], backgrounds=["log"]))
    assert seen and all(s == shape for s in seen)
    by = {(r["planner"], r["index"]): r for r in got}
    for k in range(3):
        assert by[("brake", k)]["ade_m"] > 0.1, "the braking planner's actions were not applied"
        assert by[("log", k)]["ade_m"] == 0.0
        assert ("Straight", k) in by


def _failing_from_the_second_scene(kind):
    calls = []

    def planner(observation):
        calls.append(1)
        if len(calls) <= 10:  # the first scene: 10 steps of 0.1 s
            return np.zeros(2, dtype=np.float32)
        if kind == "raise":
            raise RuntimeError("boom")
        if kind == "nan":
            return np.array([np.nan, 0.0])
        return np.zeros(5)

    return planner


@pytest.mark.parametrize(
    "kind, message",
    [("raise", "raised RuntimeError: boom"), ("nan", "non-finite"), ("shape", "shape")],
)
def test_a_bad_python_planner_is_a_clear_error_that_keeps_finished_rows(tmp_path, kind, message):
    planner = _failing_from_the_second_scene(kind)
    with pytest.raises(mdgsim.ConfigError, match=message) as e:
        mdgsim.benchmark(planners=["idm", planner], backgrounds=["log"], scenes=3, horizon_s=1.0, workers=1, chunk=1, out=tmp_path)
    assert "scenario 1" in str(e.value)
    kept = [json.loads(line) for line in (tmp_path / "scenarios.jsonl").read_text().splitlines()]
    assert [(r["index"], r["planner"]) for r in kept] == [(0, "idm"), (0, "planner")]


def test_python_planners_drive_the_sdc_only():
    with pytest.raises(mdgsim.ConfigError, match="Python planners drive the SDC"):
        mdgsim.benchmark(planners=[lambda obs: np.zeros(2)], ego=["vehicles"], scenes=1)


def test_a_checkpoint_file_is_a_planner_named_for_it():
    weights = mdgsim.MDGPolicy.pretrained().path
    got = as_list(mdgsim.benchmark(planners=[str(weights)], backgrounds=["log"], scenes=2, horizon_s=1.0, workers=1))
    assert [s["planner"] for s in got] == [weights.stem] and not got[0]["reads_logged_future"]


def test_bad_input_names_what_is_wrong(tmp_path):
    with pytest.raises(mdgsim.ConfigError, match="unknown planner 'nope'"):
        mdgsim.benchmark(planners=["nope"], **SMALL)
    with pytest.raises(mdgsim.ConfigError, match="unknown background 'traffic'"):
        mdgsim.benchmark(backgrounds=["traffic"], **SMALL)
    with pytest.raises(mdgsim.ConfigError, match="empty"):
        mdgsim.benchmark(scenarios=[], **SMALL)
    with pytest.raises(mdgsim.ConfigError, match="no scenario file matches"):
        mdgsim.benchmark(scenarios=str(tmp_path / "*.tfrecord"), **SMALL)
    with pytest.raises(mdgsim.MdgsimError, match="missing.json"):
        mdgsim.benchmark(scenarios=str(tmp_path / "missing.json"), **SMALL)
    with pytest.raises(mdgsim.ConfigError, match="unknown built-in family"):
        mdgsim.benchmark(scenarios="builtin:moon", **SMALL)
    with pytest.raises(mdgsim.ConfigError, match="horizon_s"):
        mdgsim.benchmark(horizon_s=float("nan"), scenes=1)
    with pytest.raises(mdgsim.ConfigError, match="workers"):
        mdgsim.benchmark(workers=0, scenes=1)
    with pytest.raises(mdgsim.ConfigError, match="does not exist"):
        mdgsim.benchmark(planners=[str(tmp_path / "none.safetensors")], scenes=1)
    with pytest.raises(mdgsim.ConfigError, match="a planner is a name"):
        mdgsim.benchmark(planners=[3], scenes=1)


def test_an_mdg_background_named_mdg_r_replans_every_r_steps():
    kw = dict(planners=["idm"], scenes=2, horizon_s=3.0, workers=1, seed=3)
    got = as_list(rows(backgrounds=["mdg", "mdg:10", "mdg:40"], **kw))
    by = {b: [{**r, "background": None} for r in got if r["background"] == b] for b in ("mdg", "mdg:10", "mdg:40")}
    # Ten steps (1 Hz) is MDG traffic's default: the same rows under either name.
    assert len(by["mdg"]) == 2 and by["mdg:10"] == by["mdg"] and len(by["mdg:40"]) == 2
    summaries = as_list(mdgsim.benchmark(backgrounds=["mdg:40"], **{**SMALL, **kw}))
    assert [s["background"] for s in summaries] == ["mdg:40"]
    # A Python planner meets the same traffic (Ego-v0 with MDGTraffic(replan_every=40)).
    py = as_list(rows(planners=[lambda obs: np.zeros(2, np.float32)], backgrounds=["mdg:40"], scenes=1, horizon_s=1.0))
    assert [r["background"] for r in py] == ["mdg:40"]
    for name, message in [("mdg:0", "a positive integer"), ("mdg:x", 'got "x"'),
                          ("mdg:81", r"background 'mdg:81': replan_every must be an int in \[1, 80\]"),
                          ("idm:40", "unknown background 'idm:40'")]:
        with pytest.raises(mdgsim.ConfigError, match=message):
            mdgsim.benchmark(backgrounds=[name], **SMALL)


def test_an_interrupted_run_resumes_to_the_same_results(tmp_path):
    kw = dict(planners=["idm", "constant_velocity"], backgrounds=["log", "idm"], scenes=6, horizon_s=2.0, workers=1, chunk=2)
    full = as_list(mdgsim.benchmark(per_scenario=True, **kw))

    class Stop(Exception):
        pass

    calls = []

    def stop_after_first(new):
        calls.append(len(new))
        if len(calls) == 1:
            raise Stop

    with pytest.raises(Stop):
        mdgsim.benchmark(out=tmp_path, on_rows=stop_after_first, **kw)
    kept = [json.loads(line) for line in (tmp_path / "scenarios.jsonl").read_text().splitlines()]
    assert 0 < len(kept) < len(full)
    resumed = as_list(mdgsim.benchmark(per_scenario=True, out=tmp_path, resume=True, **kw))
    assert resumed == full
    saved = json.loads((tmp_path / "results.json").read_text())
    assert {"config", "rows"} <= set(saved) and len(saved["rows"]) == 4
    for f in ("scenarios.csv", "cls.png", "components.png", "cls_hist.png"):
        assert (tmp_path / f).stat().st_size > 100
    with pytest.raises(mdgsim.ConfigError, match="another configuration"):
        mdgsim.benchmark(out=tmp_path, resume=True, **{**kw, "seed": 1})


def test_ray_shards_give_the_local_results():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True)
    try:
        kw = dict(planners=["idm", "log"], backgrounds=["log", "idm"], scenes=4, horizon_s=2.0, workers=1)
        assert as_list(mdgsim.benchmark(ray=True, **kw)) == as_list(mdgsim.benchmark(**kw))
    finally:
        ray.shutdown()


def test_the_command_line_prints_the_table_and_writes_the_outputs(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "mdgsim", "bench", "--planners", "log,idm", "--backgrounds", "log,idm",
         "--scenes", "2", "--horizon-s", "2", "--quiet", "--out", str(tmp_path)],
        capture_output=True, text=True, check=True,
    ).stdout
    assert "CLS-NR (log)" in out and "CLS-R (idm)" in out and "| idm |" in out
    assert (tmp_path / "results.json").exists() and (tmp_path / "cls.png").exists()
    bad = subprocess.run([sys.executable, "-m", "mdgsim", "bench", "--planners", "nope", "--scenes", "1"],
                         capture_output=True, text=True)
    assert bad.returncode == 1 and "unknown planner 'nope'" in bad.stderr
