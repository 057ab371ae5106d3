"""calibra run over a project of four real datasets: run, append episodes to one (a copy),
corrupt another, run again. The history holds both runs whole; exactly the changed datasets'
metrics moved; the corrupted dataset's checks fail with the right rows; the unchanged datasets
recomputed nothing and the run says so."""

import json
import shutil
from xml.etree import ElementTree as ET

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.conftest import NO_SHARED_DATA, SHARED_DATA

pytestmark = pytest.mark.integration

SO101 = SHARED_DATA / "lerobot_v30_so101_record_test"
INDY7 = SHARED_DATA / "isaaclab_hdf5_indy7_reach" / "datasets"
SPIKY = """-- name: spiky_episodes
-- severity: error
-- description: episodes with more than 10% jerk spikes
-- datasets: so101, grape
SELECT episode_index, jerk_spike_rate FROM episode_metrics WHERE jerk_spike_rate > 0.1 ORDER BY episode_index
"""


def _project(root):
    (root / "so101").parent.mkdir(parents=True, exist_ok=True)
    shutil.copytree(SO101, root / "so101")
    (root / "indy7").mkdir()
    shutil.copy(INDY7 / "dataset.hdf5", root / "indy7" / "dataset.hdf5")
    (root / "checks").mkdir()
    (root / "checks" / "spiky.sql").write_text(SPIKY)
    (root / "calibra.yml").write_text(f"""
name: lab
workspace: ws
checks:
  - check: nan_count == 0
  - check: verdict != NOT_CERTIFIED
    severity: warn
  - change: metric_moved
    severity: warn
  - change: episodes_removed
datasets:
  so101:
    source: so101
    reference: lerobot_v30_so101_record_test
    checks:
      - check: jerk_spike_rate < 0.05
  indy7: {{source: indy7}}
  grape: {{source: {SHARED_DATA / "lerobot_v30_piper_act_grape"}}}
  bridge:
    source: {SHARED_DATA / "rlds_bridge_v2_octo_debug"}
    options: {{fps: 5}}
""")


def _run(root, *flags):
    result = CliRunner().invoke(app, ["run", str(root), "--json", *flags])
    assert result.exit_code in (0, 1), result.output
    return result.exit_code, json.loads(result.stdout)


def _by_name(report):
    return {d["name"]: d for d in report["datasets"]}


def _means(root, run_id, dataset):
    import duckdb

    path = root / "ws" / "history" / "runs" / run_id / "metric_history.parquet"
    rows = duckdb.sql(f"SELECT metric, mean FROM read_parquet('{path}') WHERE dataset = '{dataset}'").fetchall()
    return dict(rows)


@pytest.mark.skipif(not (SO101.is_dir() and INDY7.is_dir()), reason=NO_SHARED_DATA)
def test_two_runs_keep_history_and_see_exactly_what_changed(tmp_path):
    root = tmp_path / "project"
    root.mkdir()
    _project(root)
    code, first = _run(root)
    assert code == 0, [r for d in first["datasets"] for r in d["results"] if r["status"] != "pass"]

    # Append the generated demos to indy7; replace so101 by a copy with jerk spikes planted.
    shutil.copy(INDY7 / "generated_dataset_small.hdf5", root / "indy7" / "generated_dataset_small.hdf5")
    corrupt = CliRunner().invoke(app, ["corrupt", str(root / "so101"), "--inject-spikes", "0.05", "--out",
                                       str(tmp_path / "spiked"), "--workspace", str(tmp_path / "corrupt_ws")])
    assert corrupt.exit_code == 0, corrupt.output
    shutil.rmtree(root / "so101")
    shutil.copytree(tmp_path / "spiked", root / "so101", ignore=shutil.ignore_patterns("calibra_corruption.json"))

    code, second = _run(root, "--junit-xml", str(tmp_path / "results.xml"))
    assert code == 1 and not second["ok"]
    runs = sorted(p.name for p in (root / "ws" / "history" / "runs").iterdir())
    assert runs == sorted([first["run_id"], second["run_id"]])

    d = _by_name(second)
    for unchanged in ("grape", "bridge"):
        assert d[unchanged]["computed_episodes"] == 0 and d[unchanged]["recomputed_columns"] == []
        assert _means(root, first["run_id"], unchanged) == _means(root, second["run_id"], unchanged)
    assert d["indy7"]["computed_episodes"] == 8 and d["indy7"]["reused_episodes"] == 100  # only the new demos
    for changed in ("indy7", "so101"):
        assert _means(root, first["run_id"], changed) != _means(root, second["run_id"], changed)

    results = {(name, r["check"]): r for name, ds in d.items() for r in ds["results"]}
    spiky = results[("so101", "spiky_episodes")]
    assert spiky["status"] == "fail" and [r["episode_index"] for r in spiky["sample"]] == [0, 1, 2, 3]
    jerk = results[("so101", "jerk_spike_rate < 0.05")]
    assert jerk["status"] == "fail" and {r["episode_index"] for r in jerk["sample"]} == {0, 1, 2, 3}
    assert results[("so101", "metric_moved")]["status"] == "fail"
    assert "jerk_spike_rate" in results[("so101", "metric_moved")]["message"]
    for unchanged in ("grape", "bridge"):
        assert results[(unchanged, "metric_moved")]["status"] == "pass"
    assert results[("grape", "spiky_episodes")]["status"] == "pass" and ("bridge", "spiky_episodes") not in results

    cases = ET.parse(tmp_path / "results.xml").getroot().findall(".//testsuite[@name='so101']/testcase")
    failing = {c.get("name") for c in cases if c.find("failure") is not None}
    assert {"spiky_episodes", "jerk_spike_rate < 0.05"} <= failing

    trend = CliRunner().invoke(app, ["history", "so101", "--project", str(root), "--metric", "jerk_spike_rate",
                                     "--json"])
    assert trend.exit_code == 0, trend.output
    (series,) = json.loads(trend.stdout)["metrics"]
    assert series["runs"] == 2 and series["last"] > series["first"]

