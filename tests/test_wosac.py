"""``mdgsim.wosac`` / ``mdgsim wosac``: the official test submission
scores the official values under every config, a written submission
scores the same, simulated rollouts score (and say whether they read the
logged future), and bad input is a clear ``mdgsim`` error."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import mdgsim
from mdgsim.sim_agents import markdown_table

from .conftest import SHARED_DATA

SUBMISSION = SHARED_DATA / "wosac" / "test_submission.binproto"


@pytest.fixture
def submission_path() -> Path:
    if not SUBMISSION.exists():
        pytest.skip(f"fixture {SUBMISSION} is absent (../shared/data not present in this checkout)")
    return SUBMISSION


@pytest.mark.parametrize("config", ["2024", "2025", "testdata"])
def test_the_official_submission_scores_every_official_value(womd_path, submission_path, config):
    official = {"2024": "challenge_2024", "2025": "challenge_2025", "testdata": "testdata_test_config"}[config]
    want = json.loads((SHARED_DATA / "wosac" / f"637f20cafde22ff8__test_submission__{official}.json").read_text())
    got = mdgsim.wosac(womd_path, submission=submission_path, config=config)
    assert got["config"] == official and got["scenario_id"] == "637f20cafde22ff8"
    for section in ("metrics", "bucketed"):
        assert set(got[section]) == set(want[section]), section
        for field, value in want[section].items():
            if field == "scenario_id":
                assert got[section][field] == value
            else:
                assert got[section][field] == pytest.approx(value, abs=1e-6), f"{section}.{field}"
    assert got["scenarios"][0]["metrics"] == got["metrics"]


def test_a_written_submission_round_trips(womd_path, tmp_path):
    out = tmp_path / "cv.binproto"
    sim = mdgsim.wosac(womd_path, policy="constant_velocity", write_submission=out)
    assert sim["valid_sim_agent"] is True
    again = mdgsim.wosac(womd_path, submission=out)
    assert again["metrics"] == sim["metrics"]
    assert 0.0 < sim["metrics"]["metametric"] < 1.0


def test_simulated_policies_score_and_say_whether_they_read_the_log():
    results = [mdgsim.wosac("builtin", policy=p, scenes=2, workers=2) for p in ("log", "constant_velocity", "idm")]
    log, cv, idm = results
    assert log["valid_sim_agent"] is False and idm["valid_sim_agent"] is False and cv["valid_sim_agent"] is True
    assert log["metrics"]["average_displacement_error"] == 0.0
    assert len(log["scenarios"]) == 2 and log["scenario_id"] is None
    for r in results:
        m = r["metrics"]
        assert m["metametric"] == pytest.approx(sum(s["metrics"]["metametric"] for s in r["scenarios"]) / 2, abs=1e-6)
    assert log["metrics"]["metametric"] > cv["metrics"]["metametric"]
    table = markdown_table(results)
    assert "**no** (reads the logged future)" in table and "| constant_velocity | yes |" in table
    # Deterministic, and the same on one or two workers.
    assert mdgsim.wosac("builtin", policy="idm", scenes=2, workers=1)["metrics"] == idm["metrics"]


def test_the_command_line_scores_and_writes_json(womd_path, submission_path, tmp_path):
    out = tmp_path / "m.json"
    p = subprocess.run(
        [sys.executable, "-m", "mdgsim", "wosac", str(womd_path), "--submission", str(submission_path),
         "--config", "2024", "--json", str(out), "--quiet"],
        capture_output=True, text=True,
    )
    assert p.returncode == 0, p.stderr
    assert "| test_submission | (submission) | 1 | 0.2283 |" in p.stdout
    got = json.loads(out.read_text())
    assert got["metrics"]["metametric"] == pytest.approx(0.2283492237329483, abs=1e-6)
    p = subprocess.run([sys.executable, "-m", "mdgsim", "wosac", "builtin", "--policy", "log", "--scenes", "1", "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "not a valid sim agent" in p.stdout


def test_bad_input_is_a_clear_error(womd_path, gpudrive_path, submission_path, tmp_path):
    cut = tmp_path / "cut.binproto"
    cut.write_bytes(submission_path.read_bytes()[:1000])
    with pytest.raises(mdgsim.MdgsimError, match="cut.binproto.*not a SimAgentsChallengeSubmission"):
        mdgsim.wosac(womd_path, submission=cut)
    with pytest.raises(mdgsim.MdgsimError, match="637f20cafde22ff8 is in the submission but in none of the 1 scenarios"):
        mdgsim.wosac(gpudrive_path, submission=submission_path)
    with pytest.raises(mdgsim.MdgsimError, match="no such file|does not exist|not found"):
        mdgsim.wosac(womd_path, submission=tmp_path / "none.binproto")
    with pytest.raises(mdgsim.ConfigError, match="either submission= .* or policy="):
        mdgsim.wosac(womd_path)
    with pytest.raises(mdgsim.ConfigError, match="unknown WOSAC config '2026'"):
        mdgsim.wosac(womd_path, submission=submission_path, config="2026")
    with pytest.raises(mdgsim.ConfigError, match="unknown sim-agent policy 'walk'"):
        mdgsim.wosac("builtin", policy="walk")
    with pytest.raises(mdgsim.ConfigError, match="score 32 rollouts per scenario, got rollouts=8"):
        mdgsim.wosac("builtin", policy="idm", rollouts=8)
    with pytest.raises(mdgsim.ConfigError, match="not built-in scenes"):
        mdgsim.wosac("builtin", submission=submission_path)


def test_the_benchmark_gains_wosac_rows_for_its_backgrounds(tmp_path):
    out = tmp_path / "b"
    table = mdgsim.benchmark(planners=["idm"], backgrounds=["log", "idm"], scenes=2, horizon_s=2.0, quiet=True,
                             workers=2, out=out, wosac=1)
    rows = table.to_dict("records") if hasattr(table, "to_dict") else table
    by_bg = {r["background"]: r for r in rows}
    assert by_bg["log"]["wosac_policy"] == "log" and by_bg["log"]["wosac_valid_sim_agent"] is False
    assert by_bg["idm"]["wosac_scenarios"] == 1
    saved = json.loads((out / "results.json").read_text())["wosac"]
    assert [w["background"] for w in saved] == ["log", "idm"]
    # The same as scoring the benchmark's first scenario directly.
    direct = mdgsim.wosac("builtin", policy="idm", scenes=1)
    assert saved[1]["realism_meta_metric"] == pytest.approx(direct["bucketed"]["realism_meta_metric"], abs=1e-7)
    with pytest.raises(mdgsim.ConfigError, match="wosac must be"):
        mdgsim.benchmark(planners=["idm"], backgrounds=["log"], scenes=1, wosac=0)


def test_mdg_policies_and_backgrounds_take_a_replan_interval():
    got = mdgsim.wosac("builtin", policy="mdg:40", scenes=1, workers=2)
    assert got["policy"] == "mdg:40" and got["valid_sim_agent"] is True
    table = mdgsim.benchmark(planners=["idm"], backgrounds=["mdg:40"], scenes=1, horizon_s=1.0, quiet=True, workers=2, wosac=1)
    rows = table.to_dict("records") if hasattr(table, "to_dict") else table
    # The benchmark's MDG traffic reads the logged future (its routes and logged rows) at any rate.
    assert rows[0]["wosac_policy"] == "mdg_traffic:40" and rows[0]["wosac_valid_sim_agent"] is False
    with pytest.raises(mdgsim.ConfigError, match="a positive integer"):
        mdgsim.wosac("builtin", policy="mdg_unguided:0", scenes=1)


def test_a_python_policy_drives_every_sim_agent(tmp_path):
    import numpy as np

    calls = []

    def coast(observations):
        calls.append(len(observations))
        return {a: np.zeros(2, dtype=np.float32) for a in observations}

    out = tmp_path / "coast.binproto"
    got = mdgsim.wosac("builtin:highway", policy=coast, scenes=1, write_submission=out)
    assert got["policy"] == "coast" and got["valid_sim_agent"] is False
    assert len(calls) == 32 * 80 and len(set(calls)) == 1, "32 episodes of 80 steps, every sim agent each step"
    assert 0.0 < got["metrics"]["metametric"] < 1.0
    assert mdgsim.wosac("builtin:highway", policy=coast, scenes=1)["metrics"] == got["metrics"]
    # The file it wrote scores the same.
    scenes = tmp_path / "s.tfrecord"
    mdgsim.save_scenarios(scenes, [mdgsim.embedded("highway", mdgsim.bench.HELD_OUT_SEED)])
    assert mdgsim.wosac(scenes, submission=out)["metrics"] == got["metrics"]
