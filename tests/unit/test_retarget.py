"""calibra retarget on generated poses with known deltas: the deltas come back, the round trip
drifts less than 1e-6 (m and rad, float64), the gripper is carried over, and bad input is exit 3."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.synth.arm import Episode
from calibra.synth.lerobot_writer import write_lerobot_v21
from calibra.transforms import retarget

RNG = np.random.default_rng(7)


def _known(n_episodes=3, frames=40):
    """Episodes whose action is [position, quaternion xyzw, gripper], integrated from known deltas."""
    episodes, known = [], {}
    for e in range(n_episodes):
        deltas = np.hstack([RNG.normal(0, 0.01, (frames - 1, 3)), RNG.normal(0, 0.05, (frames - 1, 3))])
        pos, rot = retarget.integrate(RNG.normal(0, 0.3, 3), Rotation.random(random_state=e).as_quat(), deltas,
                                      "xyzw")
        grip = (np.arange(frames) > frames // 2).astype(float)[:, None]
        action = np.hstack([pos, rot.as_quat(), grip]).astype(np.float32)
        t = np.arange(frames) / 20.0
        episodes.append(Episode(e, "reach", t, action, action.copy()))
        known[e] = deltas
    return episodes, known


def test_the_math_round_trips_in_float64():
    _, known = _known(1)
    pos, rot = retarget.integrate(np.zeros(3), np.array([0, 0, 0, 1.0]), known[0], "xyzw")
    deltas = retarget.to_deltas(pos, rot.as_quat(), "xyzw")
    assert np.abs(deltas - known[0]).max() < 1e-12
    p, r = retarget.drift(pos, rot.as_quat(), deltas, "xyzw")
    assert p < 1e-6 and r < 1e-6
    wxyz = rot.as_quat()[:, [3, 0, 1, 2]]
    assert np.abs(retarget.to_deltas(pos, wxyz, "wxyz") - known[0]).max() < 1e-12


@pytest.mark.parametrize("fmt", ["lerobot", "npz"])
def test_a_dataset_of_poses_becomes_its_deltas(tmp_path, fmt):
    episodes, known = _known()
    root = write_lerobot_v21(episodes, tmp_path / "poses", fps=20.0)
    out = tmp_path / "deltas"
    result = CliRunner().invoke(app, ["retarget", str(root), "--out", str(out), "--quat-order", "xyzw",
                                      "--out-format", fmt, "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["episodes_converted"] == 3 and summary["action_names"][-1] == "gripper[7]"
    assert summary["round_trip_drift"]["max_position"] < 1e-6 and summary["round_trip_drift"]["max_rotation_rad"] < 1e-6
    if fmt == "npz":
        got = np.load(out / "episode_000001.npz")["actions"]
    else:
        assert summary["audit"]["n_episodes"] == 3 and summary["audit"]["action_dim"] == 7
        import pyarrow.parquet as pq

        t = pq.read_table(next(out.rglob("data/**/*.parquet")))
        ep = t["episode_index"].to_numpy()
        got = np.array(t["action"].to_pylist())[ep == 1]
    assert got.shape == (39, 7)
    assert np.abs(got[:, :6] - known[1]).max() < 1e-4  # the poses were stored as float32
    assert got[-1, 6] == 1.0 and got[0, 6] == 0.0  # each frame's own gripper


def test_pad_keeps_every_frame(tmp_path):
    episodes, _ = _known(1)
    root = write_lerobot_v21(episodes, tmp_path / "poses", fps=20.0)
    out = tmp_path / "deltas"
    result = CliRunner().invoke(app, ["retarget", str(root), "--out", str(out), "--quat-order", "xyzw", "--pad",
                                      "--out-format", "npz"])
    assert result.exit_code == 0, result.output
    actions = np.load(out / "episode_000000.npz")["actions"]
    assert actions.shape == (40, 7) and not actions[-1, :6].any()


@pytest.mark.parametrize("case", ["no_order", "not_quaternions", "busy_out", "bad_order"])
def test_bad_input_is_one_line(tmp_path, make_dataset, case):
    episodes, _ = _known(1)
    poses = write_lerobot_v21(episodes, tmp_path / "poses", fps=20.0)
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "x").write_text("mine")
    args = {"no_order": [poses, "--out", tmp_path / "o"],
            "not_quaternions": [make_dataset(n_episodes=2, dim=8), "--out", tmp_path / "o", "--quat-order", "xyzw"],
            "busy_out": [poses, "--out", busy, "--quat-order", "xyzw"],
            "bad_order": [poses, "--out", tmp_path / "o", "--quat-order", "zyxw"]}[case]
    result = CliRunner().invoke(app, ["retarget", *map(str, args)])
    assert result.exit_code == 3, result.output
    assert "\n" not in result.stderr.strip() and "Traceback" not in result.output
    assert not (tmp_path / "o").exists()
