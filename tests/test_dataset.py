"""Datasets that stream: lazy index, decoding on demand, bounded memory."""

from __future__ import annotations

import os
import pickle
import struct
from pathlib import Path

import numpy as np
import pytest

import mdgsim
from mdgsim.errors import ConfigError, CorruptRecordError, ScenarioFileNotFoundError, ScenarioIndexError


def _shards(tmp_path: Path) -> list[Path]:
    a, b = tmp_path / "part-0.tfrecord", tmp_path / "part-1.tfrecord"
    mdgsim.save_scenarios(a, [mdgsim.embedded("t_junction", k) for k in range(3)])
    mdgsim.save_scenarios(b, [mdgsim.embedded("intersection", k) for k in range(2)], gzip=True)
    return [a, b]


def _offset(data: bytes, record: int) -> int:
    at = 0
    for _ in range(record):
        (n,) = struct.unpack_from("<Q", data, at)
        at += 16 + n
    return at


def test_a_glob_gives_the_scenarios_of_eager_loading_in_order(tmp_path: Path) -> None:
    files = _shards(tmp_path)
    eager = [s for f in files for s in mdgsim.load_scenarios(f)]
    ds = mdgsim.ScenarioDataset(str(tmp_path / "part-*.tfrecord"))
    assert ds.files == [str(f) for f in files]
    assert len(ds) == len(eager) == 5
    assert [ds[k] for k in range(5)] == eager
    assert [ds[k] for k in reversed(range(5))] == eager[::-1]
    assert list(ds) == eager and ds[-1] == eager[-1]
    assert ds.locate(4) == (str(files[1]), 1)
    # Index files are hidden beside the shards: the glob does not match them.
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".mdgidx")) == [
        ".part-0.tfrecord.mdgidx",
        ".part-1.tfrecord.mdgidx",
    ]
    # Reopened from the indexes, and through pickling.
    assert list(pickle.loads(pickle.dumps(ds))) == eager
    with pytest.raises(ScenarioIndexError, match="out of range"):
        ds[5]


def test_an_env_over_a_dataset_steps_as_over_its_loaded_scenarios(tmp_path: Path) -> None:
    files = _shards(tmp_path)
    eager = [s for f in files for s in mdgsim.load_scenarios(f)]
    kw = dict(num_envs=3, agents_per_env=4, threads=2, terminate_on_collision=False)
    lazy = mdgsim.VectorEnv(scenarios=mdgsim.ScenarioDataset([str(f) for f in files]), **kw)
    loaded = mdgsim.VectorEnv(scenarios=eager, **kw)
    o1, _ = lazy.reset(seed=3)
    o2, _ = loaded.reset(seed=3)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(250):  # past the end of the 91-step logs: scenes restart
        a = rng.uniform(-1, 1, (lazy.num_rows, 2)).astype(np.float32)
        out1 = [x.copy() for x in lazy.step(a)]
        out2 = loaded.step(a)
        assert all(np.array_equal(x, y) for x, y in zip(out1, out2))
    # The PettingZoo env takes the glob (opened as a dataset) too.
    env = mdgsim.parallel_env(scenarios=str(tmp_path / "part-*.tfrecord"))
    env.reset(seed=0)
    assert env.agents


def test_a_corrupt_record_is_reported_with_its_file_and_record_when_reached(tmp_path: Path) -> None:
    path = tmp_path / "shard.tfrecord"
    mdgsim.save_scenarios(path, [mdgsim.embedded("t_junction", k) for k in range(4)])
    data = bytearray(path.read_bytes())
    data[_offset(bytes(data), 2) + 40] ^= 0x10
    path.write_bytes(bytes(data))
    ds = mdgsim.ScenarioDataset(path)
    assert len(ds) == 4
    for k in (0, 1, 3):
        assert ds[k].num_tracks > 0
    with pytest.raises(CorruptRecordError, match=rf"{path.name}: record 2: payload CRC"):
        ds[2]


def test_an_index_that_no_longer_matches_its_shard_is_rebuilt(tmp_path: Path) -> None:
    path = tmp_path / "shard.tfrecord"
    mdgsim.save_scenarios(path, [mdgsim.embedded("t_junction", 0)])
    assert len(mdgsim.ScenarioDataset(path)) == 1
    more = [mdgsim.embedded("t_junction", k) for k in range(1, 4)]
    mdgsim.save_scenarios(path, more)
    ds = mdgsim.ScenarioDataset(path)
    assert len(ds) == 3 and list(ds) == list(mdgsim.load_scenarios(path))
    # A damaged index file is rebuilt, not trusted.
    index = tmp_path / ".shard.tfrecord.mdgidx"
    index.write_bytes(b"MDGSIDX1" + b"\x00" * 60)
    assert len(mdgsim.ScenarioDataset(path)) == 3
    assert index.read_bytes()[:8] == b"MDGSIDX1" and len(index.read_bytes()) != 68


def test_index_files_go_to_the_cache_dir_when_given(tmp_path: Path) -> None:
    path = tmp_path / "data" / "shard.tfrecord"
    path.parent.mkdir()
    mdgsim.save_scenarios(path, [mdgsim.embedded("t_junction", 0)])
    ds = mdgsim.ScenarioDataset(path, cache_dir=tmp_path / "cache")
    assert len(ds) == 1
    assert [p.name for p in path.parent.iterdir()] == ["shard.tfrecord"]
    assert [p.suffix for p in (tmp_path / "cache").iterdir()] == [".mdgidx"]


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc for the resident size")
def test_memory_stays_bounded_over_ten_thousand_scenarios(tmp_path: Path) -> None:
    # 10,000 scenarios: a shard of 4 written with save_scenarios, listed 2,500 times.
    path = tmp_path / "small.tfrecord"
    mdgsim.save_scenarios(path, [mdgsim.embedded("t_junction", k) for k in range(4)])
    ds = mdgsim.ScenarioDataset([path] * 2500, cache_scenarios=8, prefetch=2)
    assert len(ds) == 10_000
    before = _rss_mb()
    peak = before
    for k in range(len(ds)):
        s = ds[k]
        assert s.num_tracks > 0
        if k % 250 == 0:
            peak = max(peak, _rss_mb())
            assert ds.cached() <= 8
    # Eager loading would hold 10,000 decoded scenarios (several GB).
    assert peak - before < 150, f"resident size grew by {peak - before:.0f} MB"


def test_bad_dataset_arguments_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ScenarioFileNotFoundError):
        mdgsim.ScenarioDataset(tmp_path / "none.tfrecord")
    with pytest.raises(ScenarioFileNotFoundError, match="no file matches"):
        mdgsim.ScenarioDataset(str(tmp_path / "none-*.tfrecord"))
    with pytest.raises(ConfigError, match="is a directory"):
        mdgsim.ScenarioDataset(tmp_path)
    with pytest.raises(ConfigError, match="at least one file"):
        mdgsim.ScenarioDataset([])
    path = tmp_path / "shard.tfrecord"
    mdgsim.save_scenarios(path, [mdgsim.embedded("t_junction", 0)])
    for kw in ({"cache_scenarios": -1}, {"cache_scenarios": 1 << 20}, {"prefetch": 1.5}, {"prefetch": True}):
        with pytest.raises(ConfigError):
            mdgsim.ScenarioDataset(path, **kw)
    with pytest.raises(ConfigError):
        mdgsim.ScenarioDataset(path)["0"]  # type: ignore[index]
    junk = tmp_path / "junk.tfrecord"
    junk.write_bytes(b"not a tfrecord file")
    with pytest.raises(mdgsim.MdgsimError, match="junk.tfrecord"):
        mdgsim.ScenarioDataset(junk)


def test_a_large_dataset_needs_max_agents_unless_the_selectors_bound_it(tmp_path: Path) -> None:
    path = tmp_path / "shard.tfrecord"
    mdgsim.save_scenarios(path, [mdgsim.embedded("t_junction", k) for k in range(2)])
    big = mdgsim.ScenarioDataset([path] * 150)  # 300 scenarios
    with pytest.raises(ConfigError, match="set max_agents"):
        mdgsim.parallel_env(scenarios=big, controlled="all_valid")
    env = mdgsim.parallel_env(scenarios=big, controlled="all_valid", max_agents=12)
    env.reset(seed=0)
    assert len(env.possible_agents) == 12 and env.agents
    # A small dataset is counted (each scenario decoded once).
    small = mdgsim.parallel_env(scenarios=mdgsim.ScenarioDataset(path), controlled="all_valid")
    valid_now = max(int(s.valid()[:, s.current_time_index].sum()) for s in mdgsim.load_scenarios(path))
    assert len(small.possible_agents) == valid_now
