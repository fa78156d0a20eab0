"""The real fixtures load through the Python API and reproduce every fact of shared/data/README.md."""

from __future__ import annotations

import numpy as np

import mdgsim


def test_womd_fixture_facts(womd_path):
    scenarios = list(mdgsim.load_scenarios(womd_path))
    assert len(scenarios) == 1
    s = scenarios[0]
    assert s.scenario_id == "637f20cafde22ff8"
    assert s.num_timesteps == 91
    assert np.allclose(np.diff(s.timestamps), 0.1, atol=1e-3)
    assert s.current_time_index == 10
    assert s.sdc_track_index == 82
    assert s.num_tracks == 83
    types = s.track_types
    assert (types.count("vehicle"), types.count("pedestrian"), types.count("cyclist")) == (70, 10, 3)
    traj, valid = s.trajectories(), s.valid()
    assert traj.shape == (83, 91, 9) and traj.dtype == np.float32
    assert valid.shape == (83, 91) and valid.dtype == np.bool_
    assert int(valid.sum()) == 4596
    assert [i for i, _ in s.tracks_to_predict] == [72, 43, 42]
    features = s.map_features()
    assert len(features) == 301
    kinds = [f["kind"] for f in features]
    assert {k: kinds.count(k) for k in set(kinds)} == {
        "lane": 199,
        "road_line": 59,
        "road_edge": 28,
        "crosswalk": 4,
        "speed_bump": 3,
        "stop_sign": 8,
    }
    assert sum(len(f["points"]) for f in features if f["kind"] != "stop_sign") == 19_628
    signals = s.signal_states()
    assert len(signals) == 91 and all(len(step) == 12 for step in signals)
    # Re-centred on the SDC at the current step; the offset maps back to the global frame.
    assert traj[82, 10, 0] == 0.0 and traj[82, 10, 1] == 0.0
    ox, oy, _ = s.origin
    assert abs(ox + 7786) < 50 and abs(oy + 6683) < 50
    # Invalid states are zeros, never data.
    assert not traj[~valid].any()


def test_womd_summary_keys(womd_path):
    summary = mdgsim.load_scenario(womd_path).summary()
    assert summary["map_feature_types"] == {
        "lane": 199,
        "road_line": 59,
        "road_edge": 28,
        "crosswalk": 4,
        "speed_bump": 3,
        "stop_sign": 8,
        "driveway": 0,
    }
    assert summary["track_types"] == {"vehicle": 70, "pedestrian": 10, "cyclist": 3, "other": 0}
    assert summary["valid_states"] == 4596
    assert summary["map_polyline_points"] == 19_628
    assert summary["dynamic_map_states_steps"] == 91
    assert summary["num_map_features"] == 301


def test_gpudrive_fixture_facts(gpudrive_path):
    s = mdgsim.load_scenario(gpudrive_path)
    summary = s.summary()
    assert summary["scenario_id"] == "db4edc9bd0c9d18c"
    assert summary["num_tracks"] == 81
    assert summary["track_types"] == {"vehicle": 68, "pedestrian": 12, "cyclist": 1, "other": 0}
    assert summary["num_timesteps"] == 91
    assert s.trajectories().shape == (81, 91, 9)
    assert summary["valid_states"] == 4802
    assert summary["num_map_features"] == 102
    assert summary["map_feature_types"] == {
        "lane": 37,
        "road_line": 7,
        "road_edge": 18,
        "crosswalk": 5,
        "speed_bump": 0,
        "stop_sign": 5,
        "driveway": 30,
    }
    assert summary["map_polyline_points"] == 5383
    assert summary["sdc_track_index"] == 80
    assert summary["dynamic_map_states_steps"] == 0
    assert summary["lane_connectivity"] == "derived_from_geometry"
    traj, valid = s.trajectories(), s.valid()
    # The file's -10000 sentinels at invalid steps must not leak into the data.
    assert not traj[~valid].any()
    assert np.abs(traj[valid][:, :2]).max() < 1000


def test_nocturne_flavour_reads_headings_as_degrees(gpudrive_path):
    radians = mdgsim.load_scenario(gpudrive_path, format="gpudrive").trajectories()[..., 3]
    degrees = mdgsim.load_scenario(gpudrive_path, format="nocturne").trajectories()[..., 3]
    assert np.allclose(np.deg2rad(radians), degrees, atol=1e-6)


def test_save_and_reload_round_trips(womd_path, tmp_path):
    original = mdgsim.load_scenario(womd_path)
    for gzip in (False, True):
        out = tmp_path / f"three{'.gz' if gzip else ''}.tfrecord"
        assert mdgsim.save_scenarios(out, [original] * 3, gzip=gzip) == 3
        back = list(mdgsim.load_scenarios(out))
        assert len(back) == 3
        for b in back:
            assert b.summary() == original.summary()
            np.testing.assert_array_equal(b.valid(), original.valid())
            np.testing.assert_allclose(b.trajectories(), original.trajectories(), atol=1e-3)
        assert mdgsim.load_scenario(out, index=2).scenario_id == original.scenario_id
