"""Top-down rendering: frame shape and dtype, agents drawn in their
controller's colour, and GIF animations from ``mdgsim render``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import mdgsim

EXTERNAL = (225, 60, 200)  # agents driven by the caller
IDM = (245, 140, 40)
LOG = (70, 130, 230)


def frame_and_state(**kw):
    """The env, its first frame, and every track's state at that step in
    track order, ``[num_tracks, 8]`` as in ``env.state()``'s columns."""
    scenario = mdgsim.embedded("highway", 4)
    env = mdgsim.parallel_env(scenarios=[scenario], render_mode="rgb_array", **kw)
    env.reset(seed=0)
    t = scenario.current_time_index
    x = scenario.trajectories()[:, t]
    state = np.column_stack([x[:, 0], x[:, 1], x[:, 3], x[:, 4], x[:, 5], x[:, 6], x[:, 7], scenario.valid()[:, t]])
    return env, env.render(), state.astype(np.float32)


@pytest.mark.parametrize("width, height", [(400, 400), (320, 200)])
def test_frame_shape_and_dtype(width, height):
    _, frame, _ = frame_and_state(render_width=width, render_height=height)
    assert frame.shape == (height, width, 3) and frame.dtype == np.uint8


@pytest.mark.parametrize("background, colour", [("idm", IDM), ("log", LOG)])
def test_pixels_under_an_agent_carry_its_colour(background, colour):
    env, frame, state = frame_and_state(controlled="sdc", background=background, render_radius_m=80.0)
    h, w, _ = frame.shape
    # The SDC, driven by the caller, is at the centre.
    assert tuple(frame[h // 2, w // 2]) == EXTERNAL
    sdc = env._cores.pool[0].sdc_track_index
    cx, cy = state[sdc, 0], state[sdc, 1]
    scale = 0.5 * min(w, h) / 80.0
    types = env._cores.pool[0].track_types
    checked = 0
    for i, (x, y, _, _, _, length, _, valid) in enumerate(state):
        if not valid or i == sdc or types[i] != "vehicle":
            continue
        near = np.hypot(state[:, 0] - x, state[:, 1] - y)
        if ((near < 6.0) & (state[:, 7] > 0)).sum() > 1:
            continue  # another box nearby
        col, row = int((x - cx) * scale + w / 2), int(h / 2 - (y - cy) * scale)
        if 0 <= col < w and 0 <= row < h:
            assert tuple(frame[row, col]) == colour, (i, col, row)
            checked += 1
    assert checked > 0


def test_scene_view_and_render_mode_none():
    _, frame, _ = frame_and_state(render_view="scene")
    assert (frame != frame[0, 0]).any()
    env = mdgsim.parallel_env(scenarios=[mdgsim.embedded("highway", 4)])
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert env.render() is None


def test_cli_writes_a_readable_gif(tmp_path, womd_path):
    out = tmp_path / "rollout.gif"
    r = subprocess.run(
        [sys.executable, "-m", "mdgsim", "render", str(womd_path), "--out", str(out), "--horizon", "12",
         "--width", "160", "--height", "120", "--background", "log", "--sdc", "idm"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (160, 120)
        assert im.n_frames == 13
        im.seek(12)
        rgb = np.asarray(im.convert("RGB"))
        assert tuple(rgb[60, 80]) == IDM, "the IDM-driven SDC at the centre"


def test_cli_render_builtin_and_bad_input(tmp_path):
    out = tmp_path / "b.gif"
    assert subprocess.run([sys.executable, "-m", "mdgsim", "render", "builtin:t_junction:2", "--out", str(out),
                           "--horizon", "3"], capture_output=True).returncode == 0
    assert out.exists()
    r = subprocess.run([sys.executable, "-m", "mdgsim", "render", "/nonexistent.tfrecord", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "nonexistent" in r.stderr
    r = subprocess.run([sys.executable, "-m", "mdgsim", "render", "builtin:volcano", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "volcano" in r.stderr
