"""Incremental materialisation: what is reused and what is recomputed (issue 2, part 5)."""

import shutil

import pyarrow.parquet as pq

import calibra
from calibra.engine import macros
from calibra.engine.open import open_catalog
from calibra.resources import data_dir
from calibra.synth import simulate_dataset, write_lerobot_v21


def _open(root, **kw):
    cat = open_catalog(str(root), **kw)
    report = cat.materialisation
    metrics = {r["episode_index"]: r for r in cat.con.sql("SELECT * FROM episode_metrics").to_arrow_table().to_pylist()}
    cat.close()
    return cat, report, metrics


def test_unchanged_dataset_recomputes_nothing(make_dataset):
    root = make_dataset()
    first, report, before = _open(root)
    assert not first.reused_landing
    assert report.computed_episodes == len(before) and report.reused_columns == []
    again, report, after = _open(root)
    assert again.reused_landing
    assert report.recomputed_columns == [] and report.computed_episodes == 0 and report.passes == 0
    assert before == after


def test_version_bump_recomputes_that_column_only(make_dataset, tmp_path):
    root = make_dataset()
    macro_dir = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), macro_dir)
    _open(root, macro_dir=macro_dir)
    path = macro_dir / "temporal" / "jitter_cv.sql"
    path.write_text(path.read_text().replace("-- version: 1", "-- version: 2"))
    _, report, metrics = _open(root, macro_dir=macro_dir)
    assert report.recomputed_columns == ["jitter_cv"]
    assert set(report.reused_columns) == set(macros.scan(macro_dir)) - {"jitter_cv"}
    assert report.computed_episodes == 0 and report.passes == 1
    versions = pq.read_schema(next(root.parent.glob("calibra_home/datasets/*/episode_metrics.parquet"))).metadata
    assert b'"jitter_cv": 2' in versions[b"calibra.materialisation"]


def test_new_episode_file_computes_that_episode_only(make_dataset):
    root = make_dataset(n_episodes=6)
    _, _, before = _open(root)
    # Record two more episodes: write a 8-episode dataset elsewhere and copy in only episode 6's file.
    more = write_lerobot_v21(simulate_dataset(8, 80, 7, 50.0, seed=9), root.parent / "more")
    new_file = next(more.rglob("episode_000006.parquet"))
    shutil.copy(new_file, root / "data" / "chunk-000" / new_file.name)
    cat, report, after = _open(root)
    assert not cat.reused_landing
    assert report.computed_episodes == 1 and report.reused_episodes == 6
    # Only the metrics that read dataset-wide constants (ranges, grippers) are recomputed whole.
    relative = {m.name for m in macros.scan().values() if m.relative}
    assert relative and set(report.recomputed_columns) == relative
    assert set(after) == set(before) | {6}
    assert all({k: v for k, v in after[e].items() if k not in relative}
               == {k: v for k, v in before[e].items() if k not in relative} for e in before)


def test_removed_episode_is_dropped(make_dataset):
    root = make_dataset(n_episodes=6)
    _open(root)
    next(root.rglob("episode_000003.parquet")).unlink()
    _, report, after = _open(root)
    assert report.dropped_episodes == 1 and 3 not in after and report.computed_episodes == 0


def test_notebook_sees_the_same_tables_as_the_cli(make_dataset):
    import duckdb

    root = make_dataset()
    with calibra.open(root) as ds:
        expected = ds.sql("SELECT * FROM episode_metrics ORDER BY episode_index").rows()
        db = ds.workspace / "calibra.duckdb"
    con = duckdb.connect(str(db), read_only=True)
    tables = {r[0] for r in con.sql("SELECT table_name FROM information_schema.tables").fetchall()}
    assert {"steps", "episodes", "episode_metrics", "dataset_metrics", "flags", "outliers"} <= tables
    assert con.sql("SELECT * FROM episode_metrics ORDER BY episode_index").fetchall() == expected
    # The macros live in the database file too, so a notebook can call them.
    assert con.execute("SELECT jitter_cv(dt) > 0 FROM step_intervals").fetchall() == [(True,)]
