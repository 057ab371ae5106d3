"""The transforms on real data. calibra retarget on the Isaac Lab franka set: its recorded
end-effector poses (obs/eef_pos, obs/eef_quat, w first as Isaac Lab stores them) become
local-frame deltas whose round trip drifts below 1e-6 m and 1e-6 rad, written as a LeRobot
dataset calibra audits. calibra fix on the two sets whose meta/ the data contradicts: afterwards
neither calibra nor lerobot-doctor finds a metadata fault, and LeRobot's own loader reads them."""

import json
import os
import shutil
import subprocess

import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from tests.conftest import NO_SHARED_DATA, SHARED_DATA, shared_path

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


DOCTOR = os.environ.get("LEROBOT_DOCTOR") or shutil.which("lerobot-doctor")
LEROBOT_PYTHON = os.environ.get("LEROBOT_PYTHON")  # a Python with lerobot (and torch) installed
LOAD_EVERY_EPISODE = """
import sys
from lerobot.datasets.lerobot_dataset import LeRobotDataset
ds = LeRobotDataset(repo_id="calibra/fixed", root=sys.argv[1])
last = [ds[int(i) - 1]["episode_index"].item() for i in ds.meta.episodes["dataset_to_index"]]
print(len(ds), ds.num_episodes, last)
"""
# The two sets whose meta/ the data contradicts (../shared/data/README.md): reachy2's totals are
# copied from a 50-episode original, smolvla declares 105 episodes and holds 19.
BROKEN_META = ["lerobot_v30_reachy2_apple_storage", "lerobot_v30_piper_smolvla_carrot_mango"]


def _fixed(name, tmp_path):
    out = tmp_path / f"{name}_fixed"
    result = CliRunner().invoke(app, ["fix", shared_path(name), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout)


@pytest.mark.parametrize("name", BROKEN_META)
def test_fix_leaves_none_of_the_metadata_findings(name, tmp_path):
    out, r = _fixed(name, tmp_path)
    assert {f["check"] for f in r["findings"]} >= {"metadata"}
    assert all(f["before"] > 0 and f["after"] == 0 for f in r["findings"]), r["findings"]
    assert r["video_features_dropped"]  # neither set ships its mp4 files
    with calibra.open(out) as ds:
        n = ds.sql("SELECT count(*) AS n FROM steps").to_dicts()[0]["n"]
        checks = {f["metric"] for f in ds.sql("SELECT metric FROM flags").to_dicts()}
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["total_frames"] == n and info["splits"] == {"train": f"0:{info['total_episodes']}"}
    assert not checks & {"metadata", "missing_episodes", "episode_length", "index_continuity", "stats_json"}


@pytest.mark.skipif(DOCTOR is None, reason="lerobot-doctor is not installed (pip install lerobot-doctor, or set "
                                           "LEROBOT_DOCTOR to its executable; .ci/run does)")
@pytest.mark.parametrize("name", BROKEN_META)
def test_lerobot_doctor_finds_no_metadata_failure_after_fix(name, tmp_path):
    def failures(root):
        p = subprocess.run([DOCTOR, "check", str(root), "--json"], capture_output=True, text=True, timeout=900)
        return [m["message"] for c in json.loads(p.stdout)["checks"] for m in c["messages"]
                if m["severity"] == "FAIL" and ("Metadata" in c["name"] or "Video" in c["name"])]

    assert failures(shared_path(name)), "lerobot-doctor finds nothing wrong with the source: nothing to prove"
    out, _ = _fixed(name, tmp_path)
    assert failures(out) == []


@pytest.mark.skipif(LEROBOT_PYTHON is None, reason="LeRobot's loader needs torch and torchvision, too heavy for CI: "
                                                   "set LEROBOT_PYTHON to a Python with lerobot installed")
@pytest.mark.parametrize("name", BROKEN_META)
def test_lerobots_own_loader_reads_the_fixed_dataset(name, tmp_path):
    out, r = _fixed(name, tmp_path)
    p = subprocess.run([LEROBOT_PYTHON, "-c", LOAD_EVERY_EPISODE, str(out)], capture_output=True, text=True,
                       timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert p.returncode == 0, p.stderr[-2000:]
    frames, episodes, last = p.stdout.split(maxsplit=2)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert int(frames) == info["total_frames"] and int(episodes) == r["episodes_kept"]
    assert json.loads(last) == list(range(r["episodes_kept"]))


@pytest.mark.skipif(LEROBOT_PYTHON is None, reason="LeRobot's loader needs torch and torchvision, too heavy for CI: "
                                                   "set LEROBOT_PYTHON to a Python with lerobot installed")
def test_lerobots_own_loader_reads_a_cured_dataset(tmp_path):
    out = tmp_path / "grape_cured"
    result = CliRunner().invoke(app, ["cure", shared_path("lerobot_v30_piper_act_grape"), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    p = subprocess.run([LEROBOT_PYTHON, "-c", LOAD_EVERY_EPISODE, str(out)], capture_output=True, text=True,
                       timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert p.returncode == 0, p.stderr[-2000:]
    frames, episodes, _ = p.stdout.split(maxsplit=2)
    assert int(frames) == r["frames_after"] and int(episodes) == len(r["per_episode"])
