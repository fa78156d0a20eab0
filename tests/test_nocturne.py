"""Nocturne's real JSON layout (objects without ids or heights, 2-D
positions, headings in degrees with -10000 at invalid steps, roads with
only geometry and type, an empty tl_states object), and JSON bytes that
are not text."""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

import mdgsim

INVALID = -10000.0


def nocturne_document(scenario: mdgsim.Scenario) -> dict:
    """``scenario`` written in Nocturne's layout, independently of the loader."""
    traj, valid = scenario.trajectories(), scenario.valid()
    types = scenario.track_types
    objects = []
    for i in range(scenario.num_tracks):
        ok = valid[i]
        first = int(np.flatnonzero(ok)[0]) if ok.any() else 0
        objects.append(
            {
                "position": [
                    {"x": float(s[0]), "y": float(s[1])} if v else {"x": INVALID, "y": INVALID}
                    for s, v in zip(traj[i], ok)
                ],
                "width": float(traj[i, first, 7]) or 2.0,
                "length": float(traj[i, first, 6]) or 4.5,
                "heading": [math.degrees(float(s[3])) if v else INVALID for s, v in zip(traj[i], ok)],
                "velocity": [
                    {"x": float(s[4]), "y": float(s[5])} if v else {"x": INVALID, "y": INVALID}
                    for s, v in zip(traj[i], ok)
                ],
                "valid": [bool(v) for v in ok],
                "goalPosition": {"x": float(traj[i, -1, 0]), "y": float(traj[i, -1, 1])},
                "type": types[i],
            }
        )
    roads = [
        {"geometry": [{"x": float(p[0]), "y": float(p[1])} for p in f["points"]], "type": f["kind"]}
        for f in scenario.map_features()
        if f["kind"] in ("lane", "road_line", "road_edge", "crosswalk", "stop_sign")
    ]
    return {"name": "example_scenario.json", "objects": objects, "roads": roads, "tl_states": {}}


def test_nocturne_layout_loads_with_index_ids_and_the_default_height(tmp_path: Path) -> None:
    source = mdgsim.embedded("t_junction", 4)
    path = tmp_path / "example_scenario.json"
    path.write_text(json.dumps(nocturne_document(source)))
    s = mdgsim.load_scenario(path, format="nocturne")
    assert s.num_tracks == source.num_tracks and s.num_timesteps == 91
    assert list(s.track_ids) == list(range(s.num_tracks))
    assert np.array_equal(s.valid(), source.valid())
    t = s.trajectories()
    ok = s.valid()
    assert np.allclose(t[ok][:, 8], 1.5), "documented default height"
    # Positions re-centred on the first valid state; headings back in radians.
    a, b = t[ok], source.trajectories()[ok]
    off = a[0, :2] - b[0, :2]
    assert np.allclose(a[:, :2] - off, b[:, :2], atol=1e-3)
    assert np.allclose(np.cos(a[:, 3]), np.cos(b[:, 3]), atol=1e-5)
    assert (t[~ok] == 0).all()
    kinds = [f["kind"] for f in s.map_features()]
    assert kinds.count("lane") == [f["kind"] for f in source.map_features()].count("lane")
    assert [f["id"] for f in s.map_features() if f["kind"] == "lane"][:3] == [0, 1, 2]
    env = mdgsim.parallel_env(scenarios=[s], controlled="vehicles", max_agents=3)
    env.reset(seed=0)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})


def test_gpudrive_layout_still_needs_ids(tmp_path: Path) -> None:
    path = tmp_path / "scene.json"
    doc = nocturne_document(mdgsim.embedded("t_junction", 4))
    doc["scenario_id"] = "x"
    path.write_text(json.dumps(doc))
    with pytest.raises(mdgsim.SchemaError, match=r"objects\[0\]"):
        mdgsim.load_scenario(path, format="gpudrive")


def test_zero_sizes_are_unknown_and_take_the_default_box_per_type(tmp_path: Path) -> None:
    # Real Nocturne files hold width = length = 0 for some of their objects.
    source = mdgsim.embedded("intersection", 2)
    doc = nocturne_document(source)
    types = [o["type"] for o in doc["objects"]]
    zeroed = [i for i in range(len(types)) if any(doc["objects"][i]["valid"])][:3]
    for i in zeroed:
        doc["objects"][i].update(width=0.0, length=0.0)
    path = tmp_path / "sizes.json"
    path.write_text(json.dumps(doc))
    s = mdgsim.load_scenario(path, format="nocturne")
    traj, valid = s.trajectories(), s.valid()
    boxes = {"vehicle": (4.5, 2.0), "pedestrian": (0.8, 0.8), "cyclist": (1.9, 0.8), "other": (1.0, 1.0)}
    for i in zeroed:
        length, width = boxes[types[i]]
        assert np.allclose(traj[i][valid[i]][:, 6], length) and np.allclose(traj[i][valid[i]][:, 7], width)
    assert s.summary()["unknown_sizes"] == int(sum(valid[i].sum() for i in zeroed))
    assert mdgsim.load_scenario(tmp_path / "sizes.json").summary()["unknown_sizes"] == s.summary()["unknown_sizes"]


def test_a_nocturne_file_loads_without_its_format_and_gpudrive_names_the_flavour(tmp_path: Path) -> None:
    source = mdgsim.embedded("t_junction", 4)
    path = tmp_path / "example_scenario.json"
    path.write_text(json.dumps(nocturne_document(source)))
    sniffed = mdgsim.load_scenario(path)
    assert sniffed == mdgsim.load_scenario(path, format="nocturne")
    assert len(list(mdgsim.load_scenarios(path))) == 1
    with pytest.raises(mdgsim.SchemaError, match='looks like Nocturne.*format "nocturne"'):
        mdgsim.load_scenario(path, format="gpudrive")
    # Objects with ids but no heights are neither layout: the GPUDrive error says how to read Nocturne.
    doc = nocturne_document(source)
    for k, o in enumerate(doc["objects"]):
        o["id"] = 1000 + k
    path.write_text(json.dumps(doc))
    with pytest.raises(mdgsim.SchemaError, match=r'objects\[0\].*height.*format "nocturne"'):
        mdgsim.load_scenario(path)
    assert mdgsim.load_scenario(path, format="nocturne").track_ids[0] == 1000


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d["objects"][0].update(width=-1.0), "must be non-negative and finite"),
        (lambda d: d["objects"][0].update(length=-4.0), "must be non-negative and finite"),
        (lambda d: d["roads"].append({"geometry": [{"x": 1e400, "y": 0.0}], "type": "stop_sign"}), "."),
    ],
)
def test_bad_sizes_and_positions_are_schema_errors(tmp_path: Path, edit, match: str) -> None:
    doc = nocturne_document(mdgsim.embedded("t_junction", 4))
    edit(doc)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc).replace("Infinity", "1e400"))
    with pytest.raises(mdgsim.DataError, match=match):
        mdgsim.load_scenario(path, format="nocturne")


def test_non_text_json_is_a_format_error_with_a_position(tmp_path: Path) -> None:
    text = json.dumps(nocturne_document(mdgsim.embedded("highway", 2))).encode()
    gz = tmp_path / "scene.json"
    gz.write_bytes(gzip.compress(text))
    with pytest.raises(mdgsim.FormatError, match="gzip-compressed bytes at byte 0"):
        mdgsim.load_scenario(gz, format="nocturne")
    bad = tmp_path / "bad.json"
    bad.write_bytes(text[:100] + b"\xff\xfe" + text[100:])
    with pytest.raises(mdgsim.FormatError, match="invalid UTF-8 at byte 100"):
        mdgsim.load_scenario(bad, format="gpudrive")
