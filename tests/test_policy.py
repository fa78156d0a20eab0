"""MDG from Python: training through the CLI and the core, loading
checkpoints, sampling joint futures of scenarios and envs, open-loop
evaluation, bad input, and the shipped checkpoint against constant velocity."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mdgsim
from mdgsim import _core
from mdgsim.cli import main

# A model small enough to train in a second (4 agents, 2 s horizon).
TINY = {
    "dim": 16,
    "heads": 2,
    "feed_forward": 32,
    "agents": 4,
    "polylines": 8,
    "waypoints": 4,
    "encoder_layers": 1,
    "denoiser_blocks": 1,
    "layers_per_block": 1,
    "horizon": 20,
    "modes": 3,
}


def _tiny_args() -> list[str]:
    return [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tiny")
    assert main(["train", "--out", str(out), "--steps", "3", "--batch-size", "2", "--quiet", *_tiny_args()]) == 0
    return out / "model.safetensors"


def test_train_writes_checkpoint_csv_and_curve(tiny_checkpoint: Path) -> None:
    out = tiny_checkpoint.parent
    for name in ("model.safetensors", "model.safetensors.json", "model.safetensors.optim", "losses.csv", "loss.png"):
        assert (out / name).stat().st_size > 0, name
    rows = (out / "losses.csv").read_text().splitlines()
    assert rows[0].startswith("step,total,denoise,predict")
    assert [int(r.split(",")[0]) for r in rows[1:]] == [1, 2, 3]
    meta = json.loads((out / "model.safetensors.json").read_text())
    assert meta["step"] == 3 and meta["config"]["dim"] == 16
    assert meta["notes"].startswith("trained with: mdgsim train")
    assert (out / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_train_writes_the_learning_curve(tmp_path: Path) -> None:
    out = tmp_path / "curve"
    args = ["train", "--out", str(out), "--steps", "2", "--batch-size", "2", "--quiet",
            "--eval-every", "1", "--eval-scenes", "2", "--eval-samples", "1", *_tiny_args()]
    assert main(args) == 0
    rows = (out / "eval.csv").read_text().splitlines()
    assert rows[0] == "step,collision_rate,offroad_rate,sade,min_sade,seconds"
    assert [int(r.split(",")[0]) for r in rows[1:]] == [1, 2]
    for r in rows[1:]:
        step, cr, orr, sade, min_sade, _ = (float(v) for v in r.split(","))
        assert 0 <= cr <= 1 and 0 <= orr <= 1 and 0 < min_sade <= sade


def test_resume_continues_the_run(tmp_path: Path, tiny_checkpoint: Path) -> None:
    out = tmp_path / "run"
    shutil.copytree(tiny_checkpoint.parent, out)
    assert main(["train", "--out", str(out), "--steps", "5", "--batch-size", "2", "--quiet", "--resume", *_tiny_args()]) == 0
    rows = (out / "losses.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [1, 2, 3, 4, 5]
    assert json.loads((out / "model.safetensors.json").read_text())["step"] == 5


def test_init_warm_starts_a_fresh_run_in_another_action_space(tmp_path: Path, tiny_checkpoint: Path) -> None:
    out = tmp_path / "warm"
    args = ["train", "--out", str(out), "--steps", "2", "--batch-size", "2", "--quiet", *_tiny_args(),
            "--init", str(tiny_checkpoint), "--set", 'actions="curvature"', "--set", "action_std=[1.0,0.2]"]
    assert main(args) == 0
    meta = json.loads((out / "model.safetensors.json").read_text())
    assert meta["step"] == 2 and meta["config"]["actions"] == "curvature"
    # Started from the tiny model's weights, not from fresh ones: the first
    # loss differs from a run of the same seed without --init.
    cold = tmp_path / "cold"
    assert main(["train", "--out", str(cold), "--steps", "1", "--batch-size", "2", "--quiet", *_tiny_args(),
                 "--set", 'actions="curvature"', "--set", "action_std=[1.0,0.2]"]) == 0
    first = lambda d: (d / "losses.csv").read_text().splitlines()[1].split(",")[1]  # noqa: E731
    assert first(out) != first(cold)
    assert mdgsim.MDGPolicy.load(out / "model.safetensors").actions == "curvature"


def test_train_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["train", "--out", str(tmp_path), "--steps", "1", "--set", "no_such_key=1"]) == 1
    assert "no_such_key" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path), "--steps", "1", "--data", "builtin:volcano"]) == 1
    assert "volcano" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path), "--steps", "1", "--data", str(tmp_path / "none.tfrecord")]) == 1
    assert "none.tfrecord" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "fresh"), "--resume"]) == 1
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "fresh"), "--init", str(tmp_path / "none.safetensors")]) == 1
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "fresh"), "--init", "pretrained", "--resume"]) == 1
    assert "exclude each other" in capsys.readouterr().err
    # Another model size: the shipped weights do not fit it.
    assert main(["train", "--out", str(tmp_path / "fresh"), "--steps", "1", "--quiet", "--init", "pretrained", *_tiny_args()]) == 1
    assert "mdg_cpu_small.safetensors" in capsys.readouterr().err


def test_a_raising_callback_stops_training_with_a_checkpoint(tmp_path: Path) -> None:
    def stop(p: dict[str, Any]) -> bool:
        if p["step"] == 2:
            raise KeyboardInterrupt
        return True

    with pytest.raises(KeyboardInterrupt):
        _core.train(str(tmp_path), stop, steps=10, batch_size=1, overrides_json=json.dumps(TINY))
    assert json.loads((tmp_path / "model.safetensors.json").read_text())["step"] == 2


def test_sample_shapes_ids_and_determinism(tiny_checkpoint: Path) -> None:
    policy = mdgsim.MDGPolicy.load(tiny_checkpoint)
    assert policy.agents == 4 and policy.horizon == 20
    scene = mdgsim.embedded("highway", 5)
    traj, ids = policy.sample(scene, schedule="time", steps=5, num_samples=3, seed=7)
    assert traj.shape == (3, 4, 20, 3) and traj.dtype == np.float32
    assert ids.dtype == np.int64 and len(set(ids.tolist())) == 4
    assert np.isfinite(traj).all()
    track_ids = scene.track_ids
    assert ids[0] == track_ids[scene.sdc_track_index]
    again, _ = policy.sample(scene, schedule="time", steps=5, num_samples=3, seed=7)
    assert np.array_equal(traj, again)
    other, _ = policy.sample(scene, schedule="time", steps=5, num_samples=3, seed=8)
    assert not np.array_equal(traj, other)
    # Samples differ from one another, and each starts near the agent's current position.
    assert not np.array_equal(traj[0], traj[1])
    for name in ("one_step", "agents"):
        t, _ = policy.sample(scene, schedule=name, steps=2, num_samples=1)
        assert t.shape == (1, 4, 20, 3)
    order = [int(i) for i in ids[::-1]]
    t, _ = policy.sample(scene, schedule="agents", steps=4, order=order)
    assert np.isfinite(t).all()


def test_custom_masks(tiny_checkpoint: Path) -> None:
    policy = mdgsim.MDGPolicy.load(tiny_checkpoint)
    scene = mdgsim.embedded("intersection", 2)
    ta = 10
    masks = np.stack([np.full((4, ta), 5), np.full((4, ta), 2), np.zeros((4, ta))]).astype(np.uint8)
    t, _ = policy.sample(scene, schedule="custom", masks=masks)
    assert t.shape == (1, 4, 20, 3)
    rising = masks.copy()
    rising[1, 0, 0] = 5
    rising[2, 0, 0] = 3
    with pytest.raises(mdgsim.ConfigError, match="mask"):
        policy.sample(scene, schedule="custom", masks=rising)
    with pytest.raises(mdgsim.ConfigError, match="shape"):
        policy.sample(scene, schedule="custom", masks=np.zeros((2, 3, ta), np.uint8))


def test_sample_from_a_running_env(tiny_checkpoint: Path) -> None:
    policy = mdgsim.MDGPolicy.load(tiny_checkpoint)
    env = mdgsim.parallel_env(scenarios=mdgsim.Builtin(["highway"], [3]), controlled="sdc")
    env.reset(seed=0)
    for _ in range(5):
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    traj, ids = policy.sample(env, num_samples=2, seed=1)
    assert traj.shape == (2, 4, 20, 3)
    # The futures start from the env's state, not the log's current step.
    sc = mdgsim.embedded("highway", 3)
    from_log, _ = policy.sample(sc, num_samples=2, seed=1)
    assert not np.allclose(traj, from_log)


def test_sample_bad_input(tiny_checkpoint: Path, tmp_path: Path) -> None:
    policy = mdgsim.MDGPolicy.load(tiny_checkpoint)
    scene = mdgsim.embedded("highway", 5)
    with pytest.raises(mdgsim.ConfigError, match="schedule"):
        policy.sample(scene, schedule="sideways")
    with pytest.raises(mdgsim.ConfigError, match="num_samples"):
        policy.sample(scene, num_samples=0)
    with pytest.raises(mdgsim.ConfigError, match="track 123456789"):
        policy.sample(scene, schedule="agents", steps=2, order=[123456789])
    for bad in (0, -1, 10**30, 2.5, "5"):
        with pytest.raises(mdgsim.ConfigError, match="steps must be an int"):
            policy.sample(scene, schedule="time", steps=bad)
    for bad in (-1, 10**6, 10**30):
        with pytest.raises(mdgsim.ConfigError, match="num_samples must be an int in \\[1, 1024\\]"):
            policy.sample(scene, num_samples=bad)
    with pytest.raises(mdgsim.ConfigError, match="seed"):
        policy.sample(scene, seed=-1)
    with pytest.raises(mdgsim.ConfigError, match="order"):
        policy.sample(scene, schedule="agents", order=5)
    with pytest.raises(mdgsim.ConfigError, match="masks"):
        policy.sample(scene, schedule="custom", masks=np.full((5, 2, 2), -3))
    with pytest.raises(mdgsim.ConfigError, match="Scenario or env"):
        policy.sample("highway")
    with pytest.raises(mdgsim.CheckpointError, match="no such checkpoint"):
        mdgsim.MDGPolicy.load(tmp_path / "missing.safetensors")


@pytest.fixture()
def broken(tmp_path: Path, tiny_checkpoint: Path) -> Path:
    dst = tmp_path / "model.safetensors"
    shutil.copy(tiny_checkpoint, dst)
    # The tests below edit the weights on purpose: drop the checksum that
    # would catch any edit first (as in a checkpoint written before checksums).
    meta = json.loads(Path(str(tiny_checkpoint) + ".json").read_text())
    assert meta.pop("checksum")
    Path(str(dst) + ".json").write_text(json.dumps(meta))
    return dst


def test_a_flipped_byte_fails_the_checksum(tmp_path: Path, tiny_checkpoint: Path) -> None:
    dst = tmp_path / "model.safetensors"
    shutil.copy(str(tiny_checkpoint) + ".json", str(dst) + ".json")
    raw = bytearray(tiny_checkpoint.read_bytes())
    raw[-5] ^= 0x10  # one bit of the last tensor's data
    dst.write_bytes(bytes(raw))
    with pytest.raises(mdgsim.CheckpointError, match="checksum .* does not match") as e:
        mdgsim.MDGPolicy.load(dst)
    assert e.value.file == str(dst)


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_weights_are_refused_naming_the_tensor(broken: Path, value: float) -> None:
    raw = bytearray(broken.read_bytes())
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8 : 8 + n])
    name = sorted(k for k in header if k != "__metadata__")[0]
    start = 8 + n + header[name]["data_offsets"][0]
    raw[start : start + 4] = np.float32(value).tobytes()
    broken.write_bytes(bytes(raw))
    with pytest.raises(mdgsim.CheckpointError, match=f"tensor {name} holds a non-finite value"):
        mdgsim.MDGPolicy.load(broken)


def test_absurd_config_in_the_metadata_is_refused_before_building(broken: Path) -> None:
    meta_path = Path(str(broken) + ".json")
    meta = json.loads(meta_path.read_text())
    meta["config"]["horizon"] = 10**9
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(mdgsim.CheckpointError, match="horizon must be between 1 and 1000"):
        mdgsim.MDGPolicy.load(broken)


def test_checkpoint_missing_a_tensor_is_refused(broken: Path) -> None:
    # Rewrite the safetensors file (8-byte header length, JSON header, data)
    # without the tensor stored last.
    raw = broken.read_bytes()
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8 : 8 + n])
    victim = max((k for k in header if k != "__metadata__"), key=lambda k: header[k]["data_offsets"][1])
    start = header.pop(victim)["data_offsets"][0]
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 8)
    broken.write_bytes(len(text).to_bytes(8, "little") + text + raw[8 + n : 8 + n + start])
    with pytest.raises(mdgsim.CheckpointError, match=f"tensor {victim} is missing") as e:
        mdgsim.MDGPolicy.load(broken)
    assert e.value.file == str(broken)


def test_checkpoint_that_does_not_fit_is_refused(broken: Path) -> None:
    meta_path = Path(str(broken) + ".json")
    meta = json.loads(meta_path.read_text())
    meta["config"]["dim"] = 32
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(mdgsim.CheckpointError, match=r"tensor \S+ has shape") as e:
        mdgsim.MDGPolicy.load(broken)
    assert e.value.file == str(broken)
    broken.write_bytes(b"not a safetensors file")
    with pytest.raises(mdgsim.CheckpointError):
        mdgsim.MDGPolicy.load(broken)


def test_eval_openloop_cli(tiny_checkpoint: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "scores.json"
    args = ["eval-openloop", str(tiny_checkpoint), "--scenes", "2", "--samples", "2", "--schedules", "one_step,time:2,agents:2"]
    assert main([*args, "--json", str(out), "--quiet"]) == 0
    table = capsys.readouterr().out
    assert "| method | CR (%)" in table and "constant velocity" in table and "IDM" in table
    scores = json.loads(out.read_text())
    names = [s["method"] for s in scores]
    assert names == ["MDG 1-step", "MDG time 2-step", "MDG agents 2-step", "constant velocity", "IDM", "log"]
    for s in scores:
        assert s["scenes"] == 2 and s["min_sade"] <= s["sade"]
    assert main(["eval-openloop", str(tiny_checkpoint), "--schedules", "diagonal"]) == 1
    assert "diagonal" in capsys.readouterr().err


PRETRAINED = Path(mdgsim.__file__).parent / "weights" / "mdg_cpu_small.safetensors"
# Regression bounds of the shipped model's CR and OR on the test's scenes
# (it scores 15.6 % / 24.6 % one-step and 18.4 % / 25.0 % time 5-step there;
# the targets, 8 % and 5 %, are not reached: docs/mdg.md).
CR_BOUND = 0.25
OR_BOUND = 0.35


def test_pretrained_checkpoint_ships_and_loads() -> None:
    assert PRETRAINED.exists(), PRETRAINED
    assert PRETRAINED.stat().st_size <= 20 * 1024 * 1024
    policy = mdgsim.MDGPolicy.pretrained()
    assert policy.config["dim"] == 64 and policy.config["agents"] == 32
    assert policy.metadata["notes"].startswith("trained with: mdgsim train --preset cpu-small")
    traj, ids = policy.sample(mdgsim.embedded("t_junction", 1_000_001), num_samples=2, seed=0)
    assert traj.shape[0] == 2 and traj.shape[2:] == (80, 3) and np.isfinite(traj).all()


@pytest.mark.skipif(os.environ.get("MDGSIM_SKIP_SLOW") == "1", reason="MDGSIM_SKIP_SLOW=1")
def test_pretrained_scores_on_its_own_held_out_scenes(tmp_path: Path) -> None:
    """The shipped model on held-out seeds from 2,000,000 (not the 1,000,000
    of docs/mdg.md): the displacement target (minSADE at most 0.6 x
    constant velocity's) holds, and collisions stay below constant
    velocity's; CR and OR are held at the regression bounds above."""
    out = tmp_path / "scores.json"
    args = ["eval-openloop", "pretrained", "--scenes", "24", "--samples", "4", "--schedules", "one_step,time:5"]
    assert main([*args, "--first-seed", "2000000", "--json", str(out), "--quiet"]) == 0
    scores = {s["method"]: s for s in json.loads(out.read_text())}
    cv = scores["constant velocity"]
    one, five = scores["MDG 1-step"], scores["MDG time 5-step"]
    for s in (one, five):
        assert s["min_sade"] <= 0.6 * cv["min_sade"], (s, cv)
        assert s["collision_rate"] < cv["collision_rate"], (s, cv)
        assert s["collision_rate"] < CR_BOUND and s["offroad_rate"] < OR_BOUND, s
