"""`mdgsim inspect` prints a human summary or the documented JSON object."""

from __future__ import annotations

import json
import subprocess
import sys

from mdgsim.cli import main

KEYS = {
    "scenario_id",
    "num_timesteps",
    "current_time_index",
    "sdc_track_index",
    "num_tracks",
    "track_types",
    "valid_states",
    "tracks_to_predict",
    "num_map_features",
    "map_feature_types",
    "map_polyline_points",
    "dynamic_map_states_steps",
}


def test_inspect_json(womd_path):
    out = subprocess.run(
        [sys.executable, "-m", "mdgsim", "inspect", str(womd_path), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    summary = json.loads(out.stdout)
    assert KEYS <= set(summary)
    assert summary["scenario_id"] == "637f20cafde22ff8"
    assert summary["tracks_to_predict"] == [72, 43, 42]
    assert set(summary["track_types"]) == {"vehicle", "pedestrian", "cyclist", "other"}
    assert set(summary["map_feature_types"]) == {
        "lane",
        "road_line",
        "road_edge",
        "crosswalk",
        "speed_bump",
        "stop_sign",
        "driveway",
    }


def test_inspect_human(gpudrive_path, capsys):
    assert main(["inspect", str(gpudrive_path)]) == 0
    out = capsys.readouterr().out
    assert "db4edc9bd0c9d18c" in out and "68 vehicle" in out and "5383" in out


def test_inspect_errors_are_reported_not_raised(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "missing.tfrecord")]) == 1
    assert "no such file" in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "x.tfrecord"), "--index", "3"]) == 1
