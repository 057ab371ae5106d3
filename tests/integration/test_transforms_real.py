"""calibra retarget on the Isaac Lab franka set: its recorded end-effector poses (obs/eef_pos,
obs/eef_quat, w first as Isaac Lab stores them) become local-frame deltas whose round trip drifts
below 1e-6 m and 1e-6 rad, written as a LeRobot dataset calibra audits."""

import json

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.conftest import NO_SHARED_DATA, SHARED_DATA

pytestmark = pytest.mark.integration
FRANKA = SHARED_DATA / "isaaclab_hdf5_franka_stack_cube" / "datasets" / "dataset.hdf5"


@pytest.mark.skipif(not FRANKA.exists(), reason=NO_SHARED_DATA)
def test_franka_poses_retarget_with_no_drift(tmp_path):
    out = tmp_path / "franka_deltas"
    result = CliRunner().invoke(app, ["retarget", str(FRANKA), "--obs-key-pos", "eef_pos", "--obs-key-quat",
                                      "eef_quat", "--gripper-dims", "6", "--out", str(out), "--json",
                                      "--workspace", str(tmp_path / "ws")])
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    assert r["quat_order"] == "wxyz"  # read from env_args: Isaac-Stack-Cube-Franka-IK-Rel-v0
    assert r["episodes_converted"] == 10 and not r["episodes_skipped"]
    assert r["round_trip_drift"]["max_position"] < 1e-6 and r["round_trip_drift"]["max_rotation_rad"] < 1e-6
    assert r["audit"]["n_episodes"] == 10 and r["audit"]["action_dim"] == 7
    assert json.loads((out / "meta" / "info.json").read_text())["features"]["action"]["names"][:3] == ["dx", "dy", "dz"]
