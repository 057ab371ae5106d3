"""Bad HDF5, TFDS and MCAP input: one line naming the file and the problem, exit 3, nothing kept.

A damaged file inside an otherwise readable source is a finding instead, as for LeRobot.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.synth import hdf5_writer, mcap_writer, rlds_writer, simulate_dataset

h5py = pytest.importorskip("h5py", reason="the hdf5 extra is not installed")
pytest.importorskip("tensorflow_datasets", reason="the rlds extra is not installed")
pytest.importorskip("mcap_ros2", reason="the mcap extra is not installed")


@pytest.fixture
def episodes():
    return simulate_dataset(4, 40, 5, 50.0, seed=2, defects={})


def _fails_cleanly(args: list[str], names: str, problem: str, home: Path) -> None:
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 3, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.output
    flat = " ".join(result.stderr.split())
    assert names in flat and problem in flat, flat
    landed = [p for p in (home / "datasets").glob("*/*")] if (home / "datasets").exists() else []
    assert not [p for p in landed if p.name in ("dataset.json", "steps") or p.name.startswith(".steps")]


def test_hdf5_without_actions(tmp_path, home):
    path = tmp_path / "no_actions.hdf5"
    with h5py.File(path, "w") as f:
        f.create_dataset("data/demo_0/obs/joint_pos", data=np.zeros((10, 3), np.float32))
    _fails_cleanly(["land", str(path)], "no_actions.hdf5", "no actions", home)


def test_hdf5_of_another_kind(tmp_path, home):
    path = tmp_path / "weights.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("layer0/kernel", data=np.zeros((4, 4), np.float32))
    _fails_cleanly(["audit", str(path)], "weights.h5", "neither data/demo_N/actions", home)


def test_truncated_hdf5(episodes, tmp_path, home):
    path = hdf5_writer.write_robomimic(episodes, tmp_path / "cut.hdf5")
    path.write_bytes(path.read_bytes()[:4000])
    _fails_cleanly(["land", str(path)], "cut.hdf5", "cannot be read as HDF5", home)


def test_truncated_hdf5_inside_a_folder_is_a_finding(episodes, tmp_path):
    folder = tmp_path / "demos"
    folder.mkdir()
    hdf5_writer.write_robomimic(episodes, folder / "a.hdf5")
    cut = hdf5_writer.write_robomimic(episodes, folder / "b.hdf5")
    cut.write_bytes(cut.read_bytes()[:4000])
    result = CliRunner().invoke(app, ["audit", str(folder), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["dataset"]["n_episodes"] == len(episodes)
    assert any(f["severity"] == "critical" and "b.hdf5" in f["message"] for f in report["findings"])


def test_mcap_without_joint_states(tmp_path, home):
    from mcap_ros2.writer import Writer

    path = tmp_path / "no_joints.mcap"
    with open(path, "wb") as fh:
        writer = Writer(fh)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data\n")
        for i in range(3):
            writer.write_message("/chatter", schema, {"data": "hi"}, log_time=i)
        writer.finish()
    _fails_cleanly(["land", str(path)], "no_joints.mcap", "no sensor_msgs/JointState topic", home)


def test_mcap_state_without_command_names_the_topics(episodes, tmp_path, home):
    path = mcap_writer.write_bag(episodes, tmp_path / "states.mcap", action_topic="/other")
    _fails_cleanly(["land", str(path)], "states.mcap", "no command topic", home)
    result = CliRunner().invoke(app, ["land", str(path), "--action-topic", "/other", "--json"])
    assert result.exit_code == 0, result.output


def test_truncated_mcap(episodes, tmp_path, home):
    path = mcap_writer.write_bag(episodes, tmp_path / "cut.mcap")
    path.write_bytes(path.read_bytes()[:2000])
    _fails_cleanly(["land", str(path)], "cut.mcap", "truncated", home)


def test_unfinished_mcap_keeps_what_was_recorded(episodes, tmp_path):
    path = mcap_writer.write_bag(episodes, tmp_path / "crashed.mcap", chunk_size=4096)
    path.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])  # the recorder died here
    result = CliRunner().invoke(app, ["audit", str(path), "--split-gap-s", "1", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert 0 < report["dataset"]["n_frames"] < sum(len(ep.action) for ep in episodes)
    assert any(f["check"] == "unfinished_bag" and f["severity"] == "critical" for f in report["findings"])


def test_tfds_without_steps(episodes, tmp_path, home):
    folder = rlds_writer.write_tfds(episodes, tmp_path / "flat")
    spec = json.loads((folder / "features.json").read_text())
    del spec["featuresDict"]["features"]["steps"]
    (folder / "features.json").write_text(json.dumps(spec))
    _fails_cleanly(["land", str(folder), "--fps", "10"], "features.json", "no 'steps' feature", home)


def test_truncated_tfrecord(episodes, tmp_path, home):
    folder = rlds_writer.write_tfds(episodes, tmp_path / "cut")
    shard = next(folder.glob("*.tfrecord*"))
    data = shard.read_bytes()
    shard.write_bytes(data[:100])  # inside the first record: nothing is left
    _fails_cleanly(["land", str(folder), "--fps", "10"], "cut", "no episode with steps", home)
    shard.write_bytes(data[: len(data) * 3 // 4])  # the first records survive: a finding
    result = CliRunner().invoke(app, ["audit", str(folder), "--fps", "10", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert 0 < report["dataset"]["n_episodes"] < len(episodes)
    assert any(f["severity"] == "critical" and "truncated" in f["message"] for f in report["findings"])


def test_unknown_format_and_empty_folder(tmp_path, home):
    (tmp_path / "empty").mkdir()
    _fails_cleanly(["land", str(tmp_path / "empty")], "empty", "is not a dataset Calibra can read", home)
    bogus = tmp_path / "notes.txt"
    bogus.write_text("hello")
    _fails_cleanly(["land", str(bogus)], "notes.txt", "unknown format", home)
