"""Bad input raises mdgsim's own exceptions, rooted at MdgsimError, naming what is wrong."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import mdgsim
from mdgsim import errors

from .conftest import tfrecord


def test_every_exception_derives_from_mdgsim_error():
    for name in errors.__all__:
        assert issubclass(getattr(errors, name), mdgsim.MdgsimError)


def test_flipped_payload_byte_names_record_and_crc(womd_path, tmp_path):
    data = bytearray(womd_path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "flipped.tfrecord"
    bad.write_bytes(bytes(data))
    with pytest.raises(mdgsim.CorruptRecordError) as info:
        mdgsim.load_scenario(bad)
    assert info.value.record == 0
    assert info.value.crc == "payload CRC"
    assert "record 0: payload CRC mismatch" in str(info.value)
    assert isinstance(info.value, mdgsim.DataError) and isinstance(info.value, ValueError)


def test_flip_in_second_record_names_record_one(womd_path, tmp_path):
    good = womd_path.read_bytes()
    data = bytearray(good + good)
    data[len(good) + 100] ^= 0x01
    bad = tmp_path / "two.tfrecord"
    bad.write_bytes(bytes(data))
    reader = mdgsim.load_scenarios(bad)
    assert next(reader).scenario_id == "637f20cafde22ff8"
    with pytest.raises(mdgsim.CorruptRecordError, match="record 1"):
        next(reader)
    # The stream ends after a corrupt record.
    assert list(reader) == []


def test_truncated_file_says_where(womd_path, tmp_path):
    good = womd_path.read_bytes()
    bad = tmp_path / "cut.tfrecord"
    bad.write_bytes(good + good[: len(good) // 3])
    with pytest.raises(mdgsim.TruncatedFileError, match="truncated at record 1") as info:
        list(mdgsim.load_scenarios(bad))
    assert info.value.record == 1


def test_non_tfrecord_file(tmp_path):
    bad = tmp_path / "readme.tfrecord"
    bad.write_text("This is a text file, not a TFRecord file.\n" * 10)
    with pytest.raises(mdgsim.FormatError, match="not a TFRecord file"):
        mdgsim.load_scenario(bad)


def test_valid_record_that_is_not_a_scenario(tmp_path):
    bad = tmp_path / "junk.tfrecord"
    bad.write_bytes(tfrecord([b"\x0f\x00\x01 this is not a protobuf"]))
    with pytest.raises(mdgsim.DecodeError, match="record 0: not a Scenario protobuf") as info:
        mdgsim.load_scenario(bad)
    assert info.value.record == 0


def test_json_missing_key_names_key_and_object_index(gpudrive_path, tmp_path):
    doc = json.loads(gpudrive_path.read_text())
    del doc["objects"][5]["velocity"]
    bad = tmp_path / "missing.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(mdgsim.SchemaError, match=r"objects\[5\]\.velocity: missing key `velocity`") as info:
        mdgsim.load_scenario(bad)
    assert info.value.field == "objects[5].velocity"


def test_json_wrong_type_names_key_and_object_index(gpudrive_path, tmp_path):
    doc = json.loads(gpudrive_path.read_text())
    doc["roads"][7]["geometry"] = "not a list"
    bad = tmp_path / "wrong.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(mdgsim.SchemaError, match=r"roads\[7\]\.geometry: expected an array, found a string"):
        mdgsim.load_scenario(bad)


def test_json_syntax_error(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text('{"objects": [')
    with pytest.raises(mdgsim.FormatError, match="invalid JSON at line 1"):
        mdgsim.load_scenario(bad)


def test_missing_file(tmp_path):
    for name in ("nope.tfrecord", "nope.json"):
        with pytest.raises(mdgsim.ScenarioFileNotFoundError, match="no such file") as info:
            mdgsim.load_scenarios(tmp_path / name)
        assert isinstance(info.value, FileNotFoundError)
        assert info.value.filename == str(tmp_path / name)


def test_unknown_format_and_bad_index(womd_path, tmp_path):
    with pytest.raises(mdgsim.ConfigError, match='unknown format "parquet"'):
        mdgsim.load_scenario(womd_path, format="parquet")
    with pytest.raises(mdgsim.FormatError, match="cannot infer the format"):
        mdgsim.load_scenario(tmp_path / "scene.bin")
    with pytest.raises(mdgsim.ScenarioIndexError, match="index 4 out of range: the file holds 1") as info:
        mdgsim.load_scenario(womd_path, index=4)
    assert isinstance(info.value, IndexError) and info.value.available == 1
    with pytest.raises(mdgsim.ConfigError, match="index must be an int in"):
        mdgsim.load_scenario(womd_path, index=-1)


def test_bad_input_never_aborts_the_interpreter(tmp_path):
    """Run the bad inputs in a child interpreter: it must exit normally, not crash."""
    bad = tmp_path / "junk.tfrecord"
    bad.write_bytes(b"\x00" * 7)
    code = (
        "import mdgsim\n"
        f"try:\n    mdgsim.load_scenario({str(bad)!r})\nexcept mdgsim.MdgsimError as e:\n    print('caught', type(e).__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "caught TruncatedFileError"


@pytest.mark.parametrize(
    "call",
    [
        lambda: mdgsim.load_scenario("x.tfrecord", index=2**70),
        lambda: mdgsim.load_scenario(123),
        lambda: list(mdgsim.load_scenarios(123)),
        lambda: mdgsim.parallel_env().reset(options=5),
        lambda: mdgsim.parallel_env().reset(seed=2**64),
        lambda: mdgsim.save_scenarios("/tmp/never-written.tfrecord", [1]),
        lambda: mdgsim.save_scenarios("/tmp/never-written.tfrecord", 5),
        lambda: mdgsim.embedded("highway", 2**70),
        lambda: mdgsim.Scenario.from_bytes(b"\xff\xff\xff"),
        lambda: mdgsim.MDGPolicy.load(123),
        lambda: mdgsim.VectorEnv(num_envs=1, agents_per_env=1, seed=-1),
        lambda: mdgsim.parallel_env(controlled=("within_m", float("nan"))),
    ],
)
def test_misuse_raises_an_mdgsim_error(call):
    with pytest.raises(mdgsim.MdgsimError):
        call()
