"""calibra query reads the dataset and nothing else: no file written, no other file read, no
setting changed back; with --allow-writes a COPY that damages the workspace is repaired."""

import json

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app


def _query(root, sql, *flags):
    return CliRunner().invoke(app, ["query", str(root), sql, "--format", "json", *flags])


@pytest.mark.parametrize("sql", ["COPY (SELECT 42) TO 'out.csv'", "EXPLAIN ANALYZE COPY (SELECT 42) TO 'out.csv'",
                                 "explain analyze copy (select 42) to 'out.csv'"])
def test_copy_is_refused_and_writes_nothing(make_dataset, tmp_path, monkeypatch, sql):
    monkeypatch.chdir(tmp_path)
    result = _query(make_dataset(n_episodes=2), sql)
    assert result.exit_code == 3 and "read-only" in result.stderr
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("sql", [
    "SELECT * FROM read_text('/etc/hostname')",
    "SELECT * FROM read_csv('/etc/passwd')",
    "SET enable_external_access = true",
    "INSTALL httpfs",
])
def test_other_files_and_settings_are_out_of_reach(make_dataset, sql):
    result = _query(make_dataset(n_episodes=2), sql)
    assert result.exit_code == 3 and "Traceback" not in result.output
    assert result.stderr.startswith("Error:")


def test_the_views_still_read_their_files(make_dataset):
    root = make_dataset(n_episodes=3)
    result = _query(root, "SELECT (SELECT count(DISTINCT episode_index) FROM steps) AS steps, "
                          "(SELECT count(*) FROM episode_metrics) AS metrics, "
                          "(SELECT count(*) > 0 FROM reference_profiles) AS refs")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == [{"steps": 3, "metrics": 3, "refs": True}]


def test_allow_writes_lets_copy_write(make_dataset, tmp_path):
    out = tmp_path / "answer.csv"
    result = _query(make_dataset(n_episodes=2), f"COPY (SELECT 42 AS answer) TO '{out}'", "--allow-writes")
    assert result.exit_code == 0, result.output
    assert out.read_text().split() == ["answer", "42"]


def test_a_table_overwritten_behind_calibras_back_is_rebuilt(make_dataset, home):
    root = make_dataset(n_episodes=3)
    before = _query(root, "SELECT episode_index, jitter_cv FROM episode_metrics ORDER BY 1")
    assert before.exit_code == 0
    table = next((home / "datasets").glob("*/episode_metrics.parquet"))
    damage = _query(root, f"COPY (SELECT 42 AS answer) TO '{table}' (FORMAT parquet)", "--allow-writes")
    assert damage.exit_code == 0, damage.output
    after = _query(root, "SELECT episode_index, jitter_cv FROM episode_metrics ORDER BY 1")
    assert after.exit_code == 0, after.output
    assert json.loads(after.stdout) == json.loads(before.stdout)


def test_a_damaged_landing_is_landed_again(make_dataset, home):
    root = make_dataset(n_episodes=3)
    assert _query(root, "SELECT 1").exit_code == 0
    episodes = next((home / "datasets").glob("*/episodes.parquet"))
    episodes.write_bytes(b"not parquet")
    result = _query(root, "SELECT count(*) AS n FROM episodes")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout) == [{"n": 3}]


def test_references_is_a_view_name_that_needs_no_quotes(make_dataset):
    result = _query(make_dataset(n_episodes=2), "SELECT count(*) > 0 AS ok FROM reference_profiles")
    assert json.loads(result.stdout) == [{"ok": True}]
    quoted = _query(make_dataset(n_episodes=2), 'SELECT count(*) > 0 AS ok FROM "references"')
    assert json.loads(quoted.stdout) == [{"ok": True}]
