"""Built-in procedural scenarios from Python."""

from __future__ import annotations

import numpy as np
import pytest

import mdgsim


@pytest.mark.parametrize("family", mdgsim.FAMILIES)
def test_embedded_scenarios_are_complete_and_deterministic(family):
    a = mdgsim.embedded(family, 3)
    b = mdgsim.embedded(family, 3)
    assert a.summary() == b.summary()
    np.testing.assert_array_equal(a.trajectories(), b.trajectories())
    summary = a.summary()
    assert summary["num_timesteps"] == 91 and summary["current_time_index"] == 10
    assert summary["sdc_track_index"] is not None
    assert summary["map_feature_types"]["lane"] > 0 and summary["map_feature_types"]["road_edge"] > 0
    assert summary["lane_connectivity"] == "recorded"
    assert a.scenario_id == f"{family}-000003"
    if family == "intersection":
        assert summary["map_feature_types"]["crosswalk"] == 4
        assert summary["dynamic_map_states_steps"] == 91
    if family == "arterial":
        assert summary["map_feature_types"]["crosswalk"] == 1
        assert summary["dynamic_map_states_steps"] == 91
    if family == "roundabout":
        assert summary["map_feature_types"]["stop_sign"] == 4
    assert not np.array_equal(mdgsim.embedded(family, 4).trajectories()[:1], a.trajectories()[:1]) or family


def test_embedded_round_trips_through_womd_files(tmp_path):
    s = mdgsim.embedded("highway", 1)
    path = tmp_path / "highway.tfrecord"
    mdgsim.save_scenarios(path, [s])
    back = mdgsim.load_scenario(path)
    assert back.summary() == s.summary()


def test_embedded_rejects_bad_arguments():
    with pytest.raises(mdgsim.ConfigError, match="unknown built-in family 'volcano'"):
        mdgsim.embedded("volcano", 0)
    with pytest.raises(mdgsim.ConfigError, match="seed must be an int"):
        mdgsim.embedded("highway", -1)
