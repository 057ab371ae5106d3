"""sim2real and transfer on the real datasets: the pairs the README reports, and severity sweeps
(noise, bias, latency, control rate) on an Isaac Lab and a LeRobot set, where the gap grows with
the severity and the component meant for the change moves most (experiments/sim2real_sweep.py
runs the same on four datasets)."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.conftest import SHARED_DATA, experiment, shared_path

pytestmark = pytest.mark.integration
FRANKA = "isaaclab_hdf5_franka_stack_cube/datasets"


def _json(*args):
    result = CliRunner().invoke(app, [*args, "--json"])
    assert result.exit_code in (0, 1, 2), result.output
    return result.exit_code, json.loads(result.stdout)


def test_franka_against_its_generated_demos_is_low_or_medium():
    code, r = _json("sim2real", shared_path(f"{FRANKA}/dataset.hdf5"),
                    shared_path(f"{FRANKA}/generated_dataset_small.hdf5"))
    assert r["risk"] in ("LOW", "MEDIUM") and code == 0


def test_franka_sim_against_the_unitree_robot_is_high_or_critical_and_names_the_dimensions():
    code, r = _json("sim2real", shared_path(f"{FRANKA}/dataset.hdf5"), shared_path("lerobot_v21_unitree_g1_inspire"))
    assert r["risk"] in ("HIGH", "CRITICAL") and code in (1, 2)
    unmatched = r["matching"]["action"]["unmatched"]["b"]
    assert len(unmatched) == 26 - 7 and "kRightHandPinky" in " ".join(unmatched)


@pytest.mark.parametrize("source, target, levels", [
    ("lerobot_v30_piper_act_grape", "lerobot_v30_so101_record_test", None),
    ("lerobot_v30_piper_act_grape", "lerobot_v30_lingzu_bimanual_open50", {"INCOMPATIBLE", "DIFFICULT"}),
    ("isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5", "lerobot_v30_lingzu_bimanual_open50",
     {"INCOMPATIBLE", "DIFFICULT"}),
])
def test_transfer_between_embodiments(source, target, levels):
    code, r = _json("transfer", shared_path(source), shared_path(target))
    assert code == {"DIRECT": 0, "ADAPT": 0, "DIFFICULT": 1, "INCOMPATIBLE": 2}[r["level"]]
    if levels:
        assert r["level"] in levels
    if source.startswith("lerobot_v30_piper") and target.startswith("lerobot_v30_so101"):
        # the Piper set is teleoperated with an SO-101 leader arm: the same six named dimensions
        assert r["dimensions"]["action_dimensionality"]["level"] == "DIRECT"
        assert r["matching"]["by"] == "name" and len(r["matching"]["shared"]) == 6


SWEEP = experiment("sim2real_sweep")


@pytest.fixture(scope="module")
def sweep_scratch(tmp_path_factory):
    """One scratch folder and workspace for every sweep: each dataset's LeRobot baseline is exported
    and landed once, not once per sweep (the corrupted copies are named by dataset and sweep)."""
    return tmp_path_factory.mktemp("sim2real_sweep")


@pytest.mark.parametrize("dataset", [f"{FRANKA}/dataset.hdf5", "lerobot_v30_piper_act_grape"])
@pytest.mark.parametrize("sweep", list(SWEEP.SWEEPS))
def test_the_gap_grows_with_the_severity(dataset, sweep, sweep_scratch):
    source = Path(shared_path(dataset))
    base = SWEEP.baseline(source, sweep_scratch, sweep_scratch / "ws")
    levels = SWEEP.SWEEPS[sweep][1][::2] + SWEEP.SWEEPS[sweep][1][-1:]  # three of the four severities
    result = SWEEP.sweep(base, sweep, sweep_scratch, sweep_scratch / "ws", levels=levels)
    gaps = [100 - p["pai"] for p in result["points"]]
    assert gaps == sorted(gaps) and gaps[-1] > gaps[0], gaps
    assert result["moved_most"] == result["meant"], result["drops"]


def test_an_assumed_rate_is_said_where_rates_are_compared(tmp_path):
    # a workspace of its own: where the shared one landed Bridge with --fps 5, that is remembered
    own = ["--workspace", str(tmp_path)]
    code, r = _json("sim2real", shared_path("rlds_bridge_v2_octo_debug"),
                    shared_path("lerobot_v30_so101_record_test"), *own)
    assert any(n.startswith("sim:") and "--sim-option fps=" in n for n in r["notes"])
    code, t = _json("transfer", shared_path("isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5"),
                    shared_path("lerobot_v30_lingzu_bimanual_open50"), *own)
    assert any(n.startswith("source:") and "assumed" in n for n in t["notes"])


def test_a_sides_bad_input_names_the_side_and_its_option():
    result = CliRunner().invoke(app, ["sim2real", str(SHARED_DATA), shared_path("lerobot_v30_so101_record_test")])
    assert result.exit_code == 3
    assert "(sim)" in result.stderr and "--sim-option format=" in result.stderr
