"""The real HDF5, RLDS and MCAP files in ../shared/data: counts as their README states, landed
values equal to what each format's own reader gives, and their oddities reported as findings."""

import json
import struct
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from tests.conftest import NO_SHARED_DATA, SHARED_DATA

pytestmark = pytest.mark.integration
h5py = pytest.importorskip("h5py", reason="the hdf5 extra is not installed")

FRANKA = SHARED_DATA / "isaaclab_hdf5_franka_stack_cube" / "datasets"
INDY7 = SHARED_DATA / "isaaclab_hdf5_indy7_reach" / "datasets"
BRIDGE = SHARED_DATA / "rlds_bridge_v2_octo_debug"
LBX = SHARED_DATA / "mcap_franka_fr3_lbx_teach"
TESTBAG = SHARED_DATA / "mcap_rosbag2_sensor_msgs_testbag"

# From ../shared/data/README.md: file -> (demos, frames).
HDF5_FILES = {
    FRANKA / "dataset.hdf5": (10, 2163),
    FRANKA / "annotated_dataset.hdf5": (10, 2163),
    FRANKA / "generated_dataset_small.hdf5": (10, 2328),
    FRANKA / "generated_dataset_small_failed.hdf5": (16, 3736),
    INDY7 / "dataset.hdf5": (100, 5523),
    INDY7 / "generated_dataset_small.hdf5": (8, 281),
}


def _need(path: Path) -> None:
    if not path.exists():
        pytest.skip(NO_SHARED_DATA)


def _steps(ds) -> dict[int, dict]:
    rows = ds.sql("SELECT episode_index, list(action ORDER BY frame_index) AS action, "
                  "list(state ORDER BY frame_index) AS state, list(timestamp ORDER BY frame_index) AS t "
                  "FROM steps GROUP BY episode_index").to_dicts()
    return {r["episode_index"]: r for r in rows}


@pytest.mark.parametrize("path", list(HDF5_FILES), ids=lambda p: f"{p.parents[1].name}/{p.name}")
def test_hdf5_files_land_every_demo_exactly(path):
    _need(path)
    n_demos, n_frames = HDF5_FILES[path]
    with calibra.open(path) as ds:
        assert (ds.info["n_episodes"], ds.info["n_frames"]) == (n_demos, n_frames)
        steps = _steps(ds)
        findings = ds.sql('SELECT "check", message FROM findings').to_dicts()
    with h5py.File(path, "r") as f:
        demos = {int(k.split("_")[1]): f["data"][k] for k in f["data"]}
        assert sorted(steps) == sorted(demos)  # episode_index is the demo number
        for n, demo in demos.items():
            np.testing.assert_array_equal(np.array(steps[n]["action"], np.float32), demo["actions"][()])
            np.testing.assert_array_equal(np.array(steps[n]["state"], np.float32), demo["obs/joint_pos"][()])
    assert any(f["check"] == "fps_unknown" for f in findings)
    if path == FRANKA / "dataset.hdf5":
        messages = " ".join(f["message"] for f in findings)
        assert "declares 3901 frames; the demos hold 2163" in messages
        assert "skips 7 key(s)" in messages
    if path.name == "generated_dataset_small_failed.hdf5":
        assert any("16 of 16 demos are marked success=False" in f["message"] for f in findings)


def test_hdf5_folder_finds_the_annotated_copy_as_near_duplicates():
    _need(FRANKA)
    with calibra.open(FRANKA) as ds:
        assert ds.info["n_episodes"] == sum(HDF5_FILES[p][0] for p in HDF5_FILES if p.parent == FRANKA)
        files = dict(ds.sql("SELECT episode_index, source_file FROM episodes").rows())
        pairs = ds.sql("SELECT episode_a, episode_b FROM near_duplicates").rows()
    # annotated_dataset.hdf5 holds the same source demos as dataset.hdf5, with annotations added.
    crossing = {tuple(sorted((files[a].split(":")[0], files[b].split(":")[0]))) for a, b in pairs}
    assert ("annotated_dataset.hdf5", "dataset.hdf5") in crossing


def _bridge_records(shard: Path):
    from tensorflow_datasets.proto import tf_example_pb2

    data = shard.read_bytes()
    offset = 0
    while offset < len(data):
        (length,) = struct.unpack_from("<Q", data, offset)
        yield tf_example_pb2.Example.FromString(data[offset + 12: offset + 12 + length])
        offset += 12 + length + 4


def test_rlds_bridge_lands_every_step_and_reports_its_truncation():
    _need(BRIDGE)
    pytest.importorskip("tensorflow_datasets", reason="the rlds extra is not installed")
    with calibra.open(BRIDGE, source_options={"fps": 5}) as ds:
        assert (ds.info["n_episodes"], ds.info["n_frames"]) == (50, 500)
        steps = _steps(ds)
        findings = ds.sql('SELECT "check", message FROM findings').to_dicts()
        splits = ds.sql("SELECT split, count(*) AS n FROM episodes GROUP BY split ORDER BY split").rows()
        tasks = ds.sql("SELECT task FROM episodes ORDER BY episode_index")["task"].to_list()
        duplicated = ds.sql("SELECT count(DISTINCT episode_b) AS n FROM near_duplicates "
                            "WHERE episode_a < 25 AND episode_b >= 25")["n"][0]
    assert splits == [("train", 25), ("val", 25)]
    folder = BRIDGE / "bridge_dataset" / "1.0.0"
    index = 0
    for split in ("train", "val"):
        for example in _bridge_records(next(folder.glob(f"*-{split}.tfrecord*"))):
            feature = example.features.feature
            action = np.array(feature["steps/action"].float_list.value, np.float32).reshape(-1, 7)
            state = np.array(feature["steps/observation/state"].float_list.value, np.float32).reshape(-1, 7)
            np.testing.assert_array_equal(np.array(steps[index]["action"], np.float32), action)
            np.testing.assert_array_equal(np.array(steps[index]["state"], np.float32), state)
            assert tasks[index] == feature["steps/language_instruction"].bytes_list.value[0].decode()
            index += 1
    assert any("50 of 50 episodes do not end on an is_last step" in f["message"] for f in findings)
    assert duplicated == 25  # the val shard is a byte copy of the train shard


def test_mcap_json_bags_one_episode_per_bag():
    _need(LBX)
    pytest.importorskip("mcap", reason="the mcap extra is not installed")
    from mcap.reader import make_reader

    bags = sorted(LBX.rglob("*.mcap"))
    with calibra.open(LBX) as ds:
        assert ds.info["n_episodes"] == len(bags) == 4
        assert (ds.info["action_key"], ds.info["state_key"]) == ("/action", "/joint_states")
        steps = _steps(ds)
        durations = ds.sql("SELECT max(duration_s) AS d FROM episodes")["d"][0]
    assert durations < 10  # /robot_description's log time 0 is not on the frame clock
    for i, bag in enumerate(bags):
        with open(bag, "rb") as fh:
            msgs = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(fh).iter_messages(["/joint_states"])]
        positions = np.array([m["position"] for _, m in msgs])
        np.testing.assert_array_equal(np.array(steps[i]["state"]), positions.astype(np.float32))
        t = np.array([lt for lt, _ in msgs], np.int64)
        np.testing.assert_allclose(steps[i]["t"], (t - t[0]) / 1e9, rtol=0, atol=1e-12)


def test_rosbag2_cdr_bag_needs_a_named_command_topic(tmp_path):
    _need(TESTBAG)
    pytest.importorskip("mcap_ros2", reason="the mcap extra is not installed")
    # A workspace of its own: where the bag was landed with --action-topic, that is remembered.
    result = CliRunner().invoke(app, ["land", str(TESTBAG), "--workspace", str(tmp_path)])
    assert result.exit_code == 3
    assert "no command topic" in result.stderr and "/joint_state" in result.stderr
    with calibra.open(TESTBAG, source_options={"action_topic": "/joint_state"}) as ds:
        assert (ds.info["n_episodes"], ds.info["n_frames"]) == (1, 15)
        assert "/image" in ds.info["image_columns"]
        velocity = ds.sql("SELECT velocity FROM steps ORDER BY frame_index LIMIT 1")["velocity"][0].to_list()
    assert velocity == [0.5, -0.0, 0.8, 0.0]


@pytest.mark.parametrize("source,options", [
    (FRANKA / "dataset.hdf5", []), (INDY7, []), (BRIDGE, ["--fps", "5"]), (LBX, []),
    (TESTBAG, ["--action-topic", "/joint_state"]),
], ids=["franka", "indy7", "bridge", "lbx", "testbag"])
def test_audit_runs_the_same_on_every_format(source, options):
    _need(source)
    result = CliRunner().invoke(app, ["audit", str(source), "--json", *options])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["dataset"]["n_episodes"] > 0
    assert {m["metric"] for m in report["metrics"]} >= {"jitter_cv", "ldlj", "n_frames"}


@pytest.mark.parametrize("source,options,mode", [
    (FRANKA / "dataset.hdf5", {}, "velocity"), (INDY7 / "dataset.hdf5", {}, "velocity"),
    (BRIDGE, {"fps": 5}, "velocity"), (LBX, {}, None), (TESTBAG, {"action_topic": "/joint_state"}, "position"),
], ids=["franka", "indy7", "bridge", "lbx", "testbag"])
def test_the_control_mode_read_from_the_frames_is_the_recording_s(source, options, mode):
    # Isaac Lab's IK-relative actions and Bridge's end-effector deltas are velocity commands (the
    # shipped references say so by hand); the LBX teach bags' state does not follow the command
    # (nothing pairs: no reading); the test bag's command is its own joint state.
    _need(source)
    with calibra.open(source, source_options=options) as ds:
        read = ds.info["control_mode_read"]
    assert (read and read["mode"]) == mode, read
