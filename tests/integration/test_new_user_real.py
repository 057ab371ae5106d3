"""What a new user hit on the real datasets: a filter that rejects every episode, coresets rounded
down to nothing, failed demonstrations kept and certified, binary dimensions read as clipping,
rates pooled over episodes that disagree, and options forgotten between commands."""

import json

import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from tests.conftest import shared_path

pytestmark = pytest.mark.integration

FRANKA = "isaaclab_hdf5_franka_stack_cube/datasets"


def _run(*args):
    return CliRunner().invoke(app, list(args))


@pytest.mark.parametrize("strategy", ["diversity", "kcenter", "facility-location"])
def test_a_filter_that_rejects_everything_says_so(strategy):
    result = _run("prune", shared_path("lerobot_v30_piper_act_grape"), "--keep", "0.3", "--quality-filter",
                  "--min-ldlj", "0", "--strategy", strategy)
    assert result.exit_code == 3
    line = result.stderr.strip()
    assert "\n" not in line and "Traceback" not in result.output
    assert "rejects all 55 episodes" in line and "55 fail ldlj" in line and "--min-ldlj" in line


def test_one_episode_keeps_one():
    result = _run("prune", shared_path("lerobot_v30_seeed_rebot_b601"), "--keep", "0.3", "--json")
    assert result.exit_code == 0
    assert json.loads(result.stdout)["keep_episode_ids"] == [0]


def test_a_tiny_fraction_rounds_up_to_one_episode():
    result = _run("prune", shared_path("lerobot_v30_piper_act_grape"), "--keep", "0.001", "--json")
    assert result.exit_code == 0
    assert len(json.loads(result.stdout)["keep_episode_ids"]) == 1


def test_failed_demonstrations_are_dropped_unless_kept():
    with calibra.open(shared_path(FRANKA)) as ds:
        failed = {r[0] for r in ds.con.execute("SELECT episode_index FROM episodes WHERE NOT success").fetchall()}
        dropped = ds.prune(keep=0.3)
        kept_too = ds.prune(keep=1.0, keep_failed=True, quality_filter=False)
    assert len(failed) == 16
    assert not failed & set(dropped["keep_episode_ids"]) and failed <= set(dropped["quality_fail_ids"])
    assert all("failed_demo" in e["failed"] for e in dropped["episodes"] if e["episode_index"] in failed)
    assert failed <= set(kept_too["keep_episode_ids"])


def test_a_dataset_of_failures_is_not_certified():
    result = _run("certify", shared_path(f"{FRANKA}/generated_dataset_small_failed.hdf5"), "--json")
    report = json.loads(result.stdout)
    assert result.exit_code == 2 and report["verdict"] == "NOT CERTIFIED"
    assert "failed_demos" in [f["rule"] for f in report["failures"]]


def test_successful_demonstrations_pass_the_failed_demo_rule():
    report = json.loads(_run("certify", shared_path(f"{FRANKA}/generated_dataset_small.hdf5"), "--json").stdout)
    rule = next(r for r in report["rules"] if r["rule"] == "failed_demos")
    assert rule["value"] == 0 and rule["outcome"] == "pass"


def test_landing_options_are_remembered():
    bag = shared_path("mcap_rosbag2_sensor_msgs_testbag")
    assert _run("land", bag, "--action-topic", "/joint_state").exit_code == 0
    result = _run("query", bag, "SELECT count(*) AS n FROM episodes", "--format", "json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == [{"n": 1}]
    assert "--action-topic /joint_state" in result.stderr


@pytest.mark.parametrize("name", [f"{FRANKA}/dataset.hdf5", "lerobot_v30_reachy2_apple_storage",
                                  "rlds_bridge_v2_octo_debug", "lerobot_v21_so101_bimanual_cloth"])
def test_binary_and_parked_dimensions_are_not_clipping(name):
    # These read 1.0, 0.98, 0.72 and 0.73 when every frame of a binary, parked or resting
    # dimension at its extreme counted as a command pinned at its limit.
    with calibra.open(shared_path(name)) as ds:
        mean = ds.con.execute("SELECT avg(clipping_fraction) FROM episode_metrics").fetchall()[0][0]
    assert mean < 0.05


LBX = "mcap_franka_fr3_lbx_teach"


def test_bags_at_different_rates_declare_no_dataset_rate():
    with calibra.open(shared_path(LBX)) as ds:
        rates = [r[0] for r in ds.con.execute("SELECT fps FROM episodes ORDER BY episode_index").fetchall()]
        report = ds.audit()
        offsets = [r[0] for r in ds.con.execute("SELECT grid_offset_s FROM episode_metrics").fetchall()]
    assert rates == pytest.approx([9.95, 1.99, 1.99, 4.97], rel=0.01)  # each bag's own rate, not one pooled
    assert report["dataset"]["fps"] is None
    assert "fps_differs" in [f["check"] for f in report["findings"]]
    assert max(offsets) < 0.01  # each episode on its own grid (0.55 s off when measured against 2.84 Hz)


def test_an_export_needs_one_rate(tmp_path):
    mixed = _run("prune", shared_path(LBX), "--keep", "1.0", "--export", str(tmp_path / "mixed"))
    assert mixed.exit_code == 3 and "one fps" in mixed.stderr
    assert not (tmp_path / "mixed").exists()
    with calibra.open(shared_path(LBX)) as ds:
        ds.export([1, 2], tmp_path / "slow")
    assert json.loads((tmp_path / "slow/meta/info.json").read_text())["fps"] == pytest.approx(1.99, rel=0.01)
    again = json.loads(_run("audit", str(tmp_path / "slow"), "--json").stdout)
    assert "fps_mismatch" not in [f["check"] for f in again["findings"]]


README_CORRUPTION = ["--drop-frames", "0.1", "--inject-spikes", "0.05", "--add-jitter-ms", "50", "--freeze-joint", "3"]


def test_the_readme_corruption_reacts_on_the_so101_set(tmp_path):
    result = _run("corrupt", shared_path("lerobot_v30_so101_record_test"), *README_CORRUPTION, "--out",
                  str(tmp_path / "c"), "--json")
    assert result.exit_code == 0, result.output
    rows = {r["metric"]: r for r in json.loads(result.stdout)["metrics"]}
    assert rows["ldlj"]["corrupted"] is not None and rows["sparc"]["corrupted"] is not None
    assert rows["jerk_spike_rate"]["reacted"]


def test_corrupt_takes_an_hdf5_source(tmp_path):
    result = _run("corrupt", shared_path(f"{FRANKA}/dataset.hdf5"), "--add-jitter-ms", "10", "--inject-spikes", "0.05",
                  "--out", str(tmp_path / "c"), "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["baseline"].endswith("c.baseline")
    assert report["intended"] == {"inject_spikes": {"jerk_spike_rate": "reacted"},
                                  "add_jitter_ms": {"jitter_cv": "reacted"}}


def test_world_model_reasons_name_frames_the_episode_has(tmp_path):
    # bags of 3-5 frames; a workspace of its own, as the options differ from the other tests'
    with calibra.open(shared_path(LBX), workspace=tmp_path, source_options={"fps": 5.0}) as ds:
        result = ds.prune(keep=1.0, strategy="world-model", quality_filter=False)
        lengths = dict(ds.con.execute("SELECT episode_index, n_frames FROM episodes").fetchall())
    assert result["reasons"]
    for episode, why in result["reasons"].items():
        assert f"over all its {lengths[episode]} frames" in why or "worst around frames" in why
        if "worst around frames" in why:
            last = int(why.rsplit("-", 1)[1])
            assert last < lengths[episode]
