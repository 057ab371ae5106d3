"""Every LeRobot dataset in ../shared/data: counts equal what pyarrow reads from the files
directly, metrics equal a plain numpy computation, and each dataset's known oddities (its README)
come out as findings rather than crashes."""

import json
import math

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from tests import reference
from tests.conftest import SHARED_DATA, real_dataset_params

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("root", real_dataset_params("lerobot_"))
def test_counts_and_metrics_equal_a_direct_read(root):
    fps = json.loads((root / "meta" / "info.json").read_text())["fps"]
    files = reference.frame_files(root)
    expected = reference.frames_by_episode(files, fps)
    with calibra.open(root) as ds:
        episodes = {r["episode_index"]: r for r in ds.sql("SELECT * FROM episodes").to_dicts()}
        metrics = {r["episode_index"]: r for r in ds.sql("SELECT * FROM episode_metrics").to_dicts()}
        n_steps = ds.sql("SELECT count(*) AS n FROM steps")["n"][0]
    assert set(episodes) == set(expected) == set(metrics)
    assert n_steps == sum(pq.read_metadata(f).num_rows for f in files)
    for ep, e in expected.items():
        assert episodes[ep]["n_frames"] == metrics[ep]["n_frames"] == e["timestamp"].size
        want = reference.jitter_cv(e["timestamp"])
        assert math.isclose(metrics[ep]["jitter_cv"], want, rel_tol=1e-6, abs_tol=1e-9), ep
        assert math.isclose(metrics[ep]["dropout_rate"], reference.dropout_rate(e["timestamp"], fps),
                            abs_tol=1e-12), ep


def _audit(name):
    if not (SHARED_DATA / name).is_dir():
        pytest.skip(f"{SHARED_DATA / name} is absent")
    result = CliRunner().invoke(app, ["audit", str(SHARED_DATA / name), "--json"])
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)


def _messages(report):
    return " | ".join(f["message"] for f in report["findings"])


def test_truncated_v30_dataset_says_what_is_missing():
    report = _audit("lerobot_v30_piper_smolvla_carrot_mango")
    assert report["dataset"]["n_episodes"] == 19 and report["dataset"]["n_frames"] == 4958
    assert "declares 105 episodes; the data holds 19" in _messages(report)
    assert "declares 27623 frames; the data holds 4958" in _messages(report)
    assert report["dataset"]["action_dim"] == 6 and report["dataset"]["state_dim"] == 7


def test_inconsistent_info_json_is_reported():
    report = _audit("lerobot_v30_reachy2_apple_storage")
    assert "declares 14983 frames; the data holds 899" in _messages(report)
    assert report["dataset"]["action_dim"] == 19


def test_non_standard_feature_keys_are_detected_and_named():
    report = _audit("lerobot_v30_lingzu_bimanual_open50")
    d = report["dataset"]
    assert (d["action_key"], d["state_key"]) == ("actions", "state")
    assert any("'actions'" in n for n in d["key_notes"])
    assert d["image_columns"] == ["image"]


def test_messiest_dataset_lands_what_is_there_and_says_what_disagrees():
    report = _audit("lerobot_v21_so101_bimanual_cloth")
    assert report["dataset"]["n_episodes"] == 25 and report["dataset"]["n_frames"] == 5541
    text = _messages(report)
    assert "data/chunk-001/: 7 file(s) with another schema" in text
    assert "episode_000026" in text  # no .parquet extension, raw schema, 0 rows
    assert "data/metadata/: 171 file(s) not Parquet" in text
    mismatch = [f for f in report["findings"] if f["check"] == "fps_mismatch"]
    assert mismatch and "18.18 Hz" in mismatch[0]["message"]
    assert report["timing"]["on_grid"] is False


@pytest.mark.parametrize("name", ["lerobot_v30_so101_record_test", "lerobot_v21_unitree_g1_inspire"])
def test_recorder_timestamps_are_recognised_as_synthetic(name):
    report = _audit(name)
    assert report["timing"]["on_grid"] is True
    assert any(f["check"] == "synthetic_timestamps" for f in report["findings"])
    assert not any(f["severity"] == "critical" for f in report["findings"])


def test_query_the_real_data_from_the_cli():
    root = SHARED_DATA / "lerobot_v30_piper_act_grape"
    if not root.is_dir():
        pytest.skip(f"{root} is absent")
    sql = "SELECT episode_index, jitter_cv FROM episode_metrics ORDER BY 2 DESC LIMIT 5"
    result = CliRunner().invoke(app, ["query", str(root), sql, "--format", "json"])
    assert result.exit_code == 0, result.stderr
    rows = json.loads(result.stdout)
    assert len(rows) == 5 and rows[0]["jitter_cv"] >= rows[-1]["jitter_cv"]


def test_stale_stats_json_of_the_truncated_dataset_is_found():
    report = _audit("lerobot_v30_piper_smolvla_carrot_mango")
    stale = [f for f in report["findings"] if f["check"] == "stats_json"]
    assert {f["message"].split(" dimension(s)")[0].split()[-1] for f in stale} == {"action", "state"}
    clean = _audit("lerobot_v30_so101_record_test")
    assert not [f for f in clean["findings"] if f["check"] == "stats_json"]
    # lingzu's stats.json declares stds several times the data's on near-constant hand joints
    lingzu = _audit("lerobot_v30_lingzu_bimanual_open50")
    assert any(" std declared " in f["message"] for f in lingzu["findings"] if f["check"] == "stats_json")
