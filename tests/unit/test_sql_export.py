"""calibra sql: the SQL metrics inlined and transpiled; the DuckDB export gives episode_metrics'
values; constructs a dialect lacks are reported, never emitted; bad input is exit 3."""

import json
import math

import duckdb
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.engine import macros as registry
from calibra.engine.dialects import export

runner = CliRunner()


def test_the_duckdb_export_gives_the_materialised_values(make_dataset):
    root = make_dataset(n_episodes=5, defects={"dropped_frames": 0.3, "timestamp_jitter": 0.3}, seed=51)
    with calibra.open(root) as ds:
        steps = ds.sql("SELECT episode_index, frame_index, timestamp, camera_timestamps::DOUBLE[] AS camera_timestamps "
                       "FROM steps").to_arrow()
        fps = ds.info["fps"]
        materialised = {r["episode_index"]: r for r in ds.sql("SELECT * FROM episode_metrics").to_dicts()}
    con = duckdb.connect()
    con.register("steps", steps)
    view, *metrics = export(registry.scan(), "duckdb", fps)
    con.execute(view.sql)
    assert {e.name for e in metrics} == {n for n, m in registry.scan().items() if not m.is_python}
    for e in metrics:
        for episode, value in con.sql(e.sql).fetchall():
            want = materialised[episode][e.name]
            assert (value is None and want is None) or math.isclose(value, want, rel_tol=1e-12, abs_tol=1e-15), e.name
    assert any(materialised[e]["dropout_rate"] > 0 for e in materialised)


def test_what_a_dialect_lacks_is_reported_not_emitted():
    by_name = {e.name: e for e in export(registry.scan(), "trino", 30.0)}
    assert by_name["median_dt_s"].sql is None and "exact median" in by_name["median_dt_s"].why
    assert by_name["camera_lag_std"].sql is None and "list_avg" in by_name["camera_lag_std"].why
    assert by_name["jitter_cv"].sql and "STDDEV_SAMP" in by_name["jitter_cv"].sql
    spark = {e.name: e for e in export(registry.scan(), "spark", 30.0)}
    assert "AGGREGATE(" in spark["camera_lag_std"].sql and "MACRO" not in spark["dropout_rate"].sql.upper()


def test_the_command_writes_json_and_files_and_refuses_bad_input(tmp_path):
    result = runner.invoke(app, ["sql", "--dialect", "spark", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["tested_against_duckdb"] and data["statements"][0]["name"] == "step_intervals"
    out = tmp_path / "metrics.sql"
    result = runner.invoke(app, ["sql", "--dialect", "trino", "--fps", "30", "--out", str(out)])
    assert result.exit_code == 0 and "not exportable to trino" in out.read_text()
    both = tmp_path / "both.json"
    result = runner.invoke(app, ["sql", "--json", "--out", str(both)])
    assert result.exit_code == 0 and json.loads(both.read_text()) == json.loads(result.stdout)
    for args, message in ((["--dialect", "nope"], "is not a dialect sqlglot knows"),
                          (["--dialect", ""], "is not a dialect sqlglot knows"),
                          (["--out", str(tmp_path)], "is a folder"),
                          (["--metric", "ldlj"], "is not a SQL metric")):
        result = runner.invoke(app, ["sql", *args])
        assert result.exit_code == 3 and message in result.output and len(result.output.strip().splitlines()) == 1


def test_a_new_sql_macro_is_exported_without_touching_the_exporter(tmp_path, monkeypatch):
    import shutil

    folder = tmp_path / "macros"
    shutil.copytree(registry.shipped(), folder)
    (folder / "temporal" / "max_dt_s.sql").write_text(
        "-- name: max_dt_s\n-- version: 1\n-- analyzer: temporal\n-- grain: episode\n-- unit: seconds\n"
        "-- better: lower\n-- needs: step_intervals(dt)\n-- description: The longest frame interval.\n"
        "CREATE OR REPLACE MACRO max_dt_s(dt) AS\n    max(dt);\n")
    monkeypatch.setenv(registry.MACROS_ENV, str(folder))
    found = {e.name: e for e in export(registry.scan(), "spark", 30.0)}
    assert "MAX(dt) AS max_dt_s" in found["max_dt_s"].sql
