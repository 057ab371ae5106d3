"""`calibra corrupt` on generated data: the corrupted copy keeps the layout and its meta/ agrees
with its data, each planted defect moves the metric meant for it, and bad requests exit 3.
The same on the real datasets is tests/integration/test_sensitivity.py."""

import json

from typer.testing import CliRunner

from calibra.cli.main import app

runner = CliRunner()


def test_every_planted_defect_moves_its_metric(make_dataset, tmp_path):
    root = make_dataset(n_episodes=16, defects={})
    out = tmp_path / "corrupted"
    result = runner.invoke(app, ["corrupt", str(root), "--drop-frames", "0.1", "--inject-spikes", "0.05",
                                 "--add-jitter-ms", "2", "--freeze-joint", "3", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.stdout + result.stderr
    report = json.loads(result.stdout)
    assert report["all_reacted"]
    assert all(any(v == "reacted" for v in checks.values()) for checks in report["intended"].values())
    audit = json.loads(runner.invoke(app, ["audit", str(out), "--json"]).stdout)
    assert not [f for f in audit["findings"] if f["check"] in ("episode_length", "metadata")], \
        "the corrupted copy's meta/ disagrees with its data"
    assert (out / "calibra_corruption.json").exists()


def test_corrupt_without_a_defect_is_bad_input(make_dataset):
    result = runner.invoke(app, ["corrupt", str(make_dataset(n_episodes=3))])
    assert result.exit_code == 3 and "no corruption asked for" in result.stderr


def test_existing_out_folder_is_refused(make_dataset, tmp_path):
    (tmp_path / "taken").mkdir()
    result = runner.invoke(app, ["corrupt", str(make_dataset(n_episodes=3)), "--drop-frames", "0.1",
                                 "--out", str(tmp_path / "taken")])
    assert result.exit_code == 3 and "already exists" in result.stderr


def test_a_joint_the_state_does_not_have_is_bad_input(make_dataset, tmp_path):
    result = runner.invoke(app, ["corrupt", str(make_dataset(n_episodes=3, dim=6)), "--freeze-joint", "40",
                                 "--out", str(tmp_path / "c")])
    assert result.exit_code == 3 and "--freeze-joint 40" in result.stderr and "6 dimensions" in result.stderr
    assert not (tmp_path / "c").exists()


def test_jitter_never_runs_the_clock_backwards(make_dataset, tmp_path):
    # 50 ms of noise on a 20 ms clock: unclipped, a third of the intervals would be zero or negative.
    root = make_dataset(n_episodes=6, fps=50.0)
    out = tmp_path / "jittered"
    result = runner.invoke(app, ["corrupt", str(root), "--add-jitter-ms", "50", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    rows = {r["metric"]: r for r in json.loads(result.stdout)["metrics"]}
    assert rows["non_increasing_steps"]["corrupted"] == 0
    assert rows["jitter_cv"]["reacted"]
    assert rows["ldlj"]["corrupted"] is not None and rows["sparc"]["corrupted"] is not None


def test_a_metric_that_moves_the_better_way_did_not_react():
    import duckdb
    import pyarrow as pa

    from calibra.engine import catalog

    con = duckdb.connect()
    con.execute("ATTACH ':memory:' AS corrupted")
    rows = {"metric": ["jerk_spike_rate", "ldlj"], "mean": [0.2, -10.0], "ci_low": [0.19, -10.1],
            "ci_high": [0.21, -9.9]}
    con.register("o_rows", pa.table(rows))
    con.register("c_rows", pa.table({**rows, "mean": [0.05, -20.0]}))  # fewer spikes (better); ldlj worse
    con.execute("CREATE TABLE dataset_metrics AS SELECT * FROM o_rows")
    con.execute("CREATE TABLE corrupted.dataset_metrics AS SELECT * FROM c_rows")
    con.execute("CREATE TABLE metrics_catalog AS SELECT * FROM (VALUES ('jerk_spike_rate', 'smoothness', "
                "'lower', 0.005), ('ldlj', 'smoothness', 'higher', 0.1)) t(name, analyzer, better, negligible)")
    reacted = {r[0]: r[-1] for r in con.execute(catalog.render("reports/corruption_reaction")).fetchall()}
    assert reacted == {"jerk_spike_rate": False, "ldlj": True}
