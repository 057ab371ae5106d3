"""calibra cure: each remedy on arrays with known answers (spikes out and clean frames untouched,
dropped frames filled, static ends cut), the command on generated LeRobot data (LeRobot v3.0 and
npz, the manifest, videos kept and their ranges moved by trim), and bad input as exit 3."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.synth.arm import Episode
from calibra.synth.lerobot_writer import write_lerobot_v21
from calibra.transforms import cure

runner = CliRunner()


def _reach(n=120, dims=3, seed=0):
    """Smooth minimum-jerk reaches, one per dimension, with a little sensor noise."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n)[:, None]
    shape = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    return shape * rng.uniform(0.5, 2.0, dims) + rng.normal(0, 1e-3, (n, dims))


def test_smooth_replaces_the_spikes_and_nothing_else():
    clean = _reach()
    spiked = clean.copy()
    spiked[[20, 61, 90], [0, 1, 2]] += [0.6, -0.8, 0.7]
    out, changed = cure.smooth(spiked, window=7)
    assert changed == 3
    assert np.abs(out - clean).max() < 0.02  # the spikes are gone...
    untouched = np.ones_like(clean, dtype=bool)
    untouched[[20, 61, 90], [0, 1, 2]] = False
    assert (out[untouched] == spiked[untouched]).all()  # ...and every other value is as it was


def test_smooth_leaves_gripper_commands_and_wrapping_angles_alone():
    x = _reach(dims=2)
    gripper = (np.arange(len(x)) % 30 == 5).astype(float)  # a one-frame open command is a command, not a spike
    angle = np.angle(np.exp(1j * np.linspace(2.8, 3.6, len(x))))  # crosses +pi and wraps to -pi
    out, changed = cure.smooth(np.column_stack([x, gripper, angle]), window=7, skip=[2])
    assert changed == 0 and (out[:, 2] == gripper).all()
    np.testing.assert_allclose(out[:, 3], angle, atol=1e-12)


def test_interpolate_fills_dropped_frames_and_holds_gripper_commands():
    t = np.arange(100) / 20.0
    kept = np.setdiff1d(np.arange(100), [10, 11, 40, 77])
    line = np.column_stack([t * 2.0, 1 - t, (t > 2.0).astype(float)])
    new_t = cure.grid(t[kept], 20.0)
    np.testing.assert_allclose(new_t, t)
    out = cure.interpolate(t[kept], line[kept], new_t, hold=[2])
    np.testing.assert_allclose(out[:, :2], line[:, :2], atol=1e-12)
    assert set(np.unique(out[:, 2])) == {0.0, 1.0}  # never half-open
    np.testing.assert_array_equal(out[:, 2], line[:, 2])


def test_interpolate_slerps_a_quaternion_block_in_either_component_order():
    rotations = Rotation.from_rotvec(np.outer(np.linspace(0, 1.2, 5), [0, 0, 1]))
    t = np.arange(5, dtype=float)
    for order in ("xyzw", "wxyz"):
        q = rotations.as_quat()
        q = q[:, [3, 0, 1, 2]] if order == "wxyz" else q
        x = np.column_stack([t, q])
        out = cure.interpolate(t[[0, 2, 4]], x[[0, 2, 4]], t, quat_blocks=[1])
        np.testing.assert_allclose(np.linalg.norm(out[:, 1:5], axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(out[:, 1:5], q, atol=1e-9)


def test_static_ends_cuts_the_rest_and_keeps_the_minimum():
    motion = _reach(n=60)
    x = np.vstack([np.repeat(motion[:1], 30, axis=0), motion, np.repeat(motion[-1:], 25, axis=0)])
    first, stop = cure.static_ends(x)
    assert 25 <= first <= 31 and 88 <= stop <= 92
    assert cure.static_ends(x, min_length=len(x)) == (0, len(x))
    first, stop = cure.static_ends(x, min_length=80)
    assert stop - first == 80


def _dataset(tmp_path, rest=20, n_episodes=4, fps=20.0, videos=False):
    episodes = []
    for e in range(n_episodes):
        motion = _reach(n=80, dims=4, seed=e)
        action = np.vstack([np.repeat(motion[:1], rest, 0), motion, np.repeat(motion[-1:], rest, 0)])
        t = np.arange(len(action)) / fps
        episodes.append(Episode(e, "reach", t, action.astype(np.float32), action.astype(np.float32)))
    root = write_lerobot_v21(episodes, tmp_path / "reaches", fps=fps)
    if videos:
        info_path = root / "meta" / "info.json"
        info = json.loads(info_path.read_text())
        info["features"]["observation.images.top"] = {"dtype": "video", "shape": [8, 8, 3], "names": None}
        info["video_path"] = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
        info_path.write_text(json.dumps(info))
        for e in range(n_episodes):
            video = root / "videos" / "chunk-000" / "observation.images.top" / f"episode_{e:06d}.mp4"
            video.parent.mkdir(parents=True, exist_ok=True)
            video.write_bytes(f"video {e}".encode())
    return root


def _cure(args):
    result = runner.invoke(app, ["cure", *map(str, args), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_trim_keeps_the_videos_and_moves_their_ranges(tmp_path):
    root = _dataset(tmp_path, videos=True)
    out = tmp_path / "trimmed"
    r = _cure([root, "--out", out, "--remedy", "trim"])
    assert not r["grid_changed"] and r["features_dropped"] == {}
    meta = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    info = json.loads((out / "meta" / "info.json").read_text())
    assert "observation.images.top" in info["features"]
    for m in meta:
        entry = r["per_episode"][str(m["episode_index"])]
        # the 20 resting frames, and the first and last few of a minimum-jerk reach, slower than 5% of its peak
        assert 19 <= entry["trimmed_start"] <= 27 and 19 <= entry["trimmed_end"] <= 27
        assert m["length"] == entry["frames_after"] == 120 - entry["trimmed_start"] - entry["trimmed_end"]
        start = m["videos/observation.images.top/from_timestamp"]
        assert start == pytest.approx(entry["trimmed_start"] / 20.0)
        assert m["videos/observation.images.top/to_timestamp"] == pytest.approx(start + m["length"] / 20.0)
    frames = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")
    assert frames["timestamp"].to_pylist()[0] == 0.0  # each episode's clock starts at its first kept frame
    audited = {row["metric"]: row for row in r["metrics"]}
    assert audited["static_fraction"]["after"] < audited["static_fraction"]["before"]


def test_interpolate_refills_a_dataset_with_dropped_frames(make_dataset, tmp_path):
    root = make_dataset(n_episodes=6, defects={"dropped_frames": 0.5}, seed=41)
    out = tmp_path / "regridded"
    r = _cure([root, "--out", out, "--remedy", "interpolate"])
    assert r["grid_changed"] and r["frames_after"] > r["frames_before"]
    metrics = {row["metric"]: row for row in r["metrics"]}
    assert metrics["dropout_rate"]["before"] > 0.01 and metrics["dropout_rate"]["after"] < 1e-9
    assert metrics["dropout_rate"]["against_interval"] == "better"


def test_npz_holds_actions_states_and_timestamps(tmp_path):
    root = _dataset(tmp_path, n_episodes=2)
    out = tmp_path / "npz"
    r = _cure([root, "--out", out, "--out-format", "npz"])
    assert "metrics" not in r and (out / "cure_manifest.json").exists()
    z = np.load(out / "episode_000001.npz")
    assert z["actions"].shape == (r["per_episode"]["1"]["frames_after"], 4) and z["states"].shape == z["actions"].shape
    assert np.allclose(np.diff(z["timestamps"]), 1 / 20.0)


def test_bad_input_is_one_line_and_exit_3(tmp_path):
    root = _dataset(tmp_path, n_episodes=2)
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "x").write_text("x")
    no_action = tmp_path / "no_action"
    info = json.loads((root / "meta" / "info.json").read_text())
    import shutil

    shutil.copytree(root, no_action)
    for p in (no_action / "data").rglob("*.parquet"):
        t = pq.read_table(p)
        pq.write_table(t.rename_columns(["motor_command" if c == "action" else c for c in t.column_names]), p)
    info["features"]["motor_command"] = info["features"].pop("action")
    (no_action / "meta" / "info.json").write_text(json.dumps(info))
    cases = [
        ([root, "--out", tmp_path / "a", "--quat-dims", "2"], "--quat-dims 2: a quaternion needs dimensions 2-5"),
        ([root, "--out", tmp_path / "a", "--quat-dims", "0"], "action values 0-3 are not unit quaternions"),
        ([root, "--out", taken], "exists and is not empty"),
        ([no_action, "--out", tmp_path / "b"], "has no action column"),
    ]
    for args, message in cases:
        result = runner.invoke(app, ["cure", *map(str, args)])
        assert result.exit_code == 3, result.output
        assert message in result.output and "Traceback" not in result.output
        assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    result = runner.invoke(app, ["cure", str(root), "--out", str(tmp_path / "c"), "--remedy", "polish"])
    assert result.exit_code == 3 and "smooth, interpolate, trim" in result.output


def test_an_interrupted_cure_leaves_nothing_that_looks_finished(tmp_path, monkeypatch):
    from calibra.transforms import cure_dataset

    root = _dataset(tmp_path, n_episodes=2)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cure_dataset, "_manifest", interrupted)  # the data is written, the manifest is not
    out = tmp_path / "cured"
    result = runner.invoke(app, ["cure", str(root), "--out", str(out)])
    assert result.exit_code != 0
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
