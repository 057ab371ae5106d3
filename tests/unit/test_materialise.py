"""Incremental materialisation: what is reused and what is recomputed (issue 2, part 5)."""

import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import calibra
from calibra.engine import macros
from calibra.engine.open import open_catalog
from calibra.resources import data_dir
from calibra.synth import simulate_dataset, write_lerobot_v21
from tests.conftest import DUMMY_EPISODES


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
    assert b'"jitter_cv": "2:' in versions[b"calibra.materialisation"]
    assert report.reasons == {"jitter_cv": "version 1 -> 2"}


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


@pytest.mark.parametrize("file, old, new, metric", [
    ("smoothness/ldlj.py", "return ldlj_batch(f.action_velocity)", "return 2 * ldlj_batch(f.action_velocity)", "ldlj"),
    ("temporal/jitter_cv.sql", "stddev_samp(dt) / nullif(avg(dt), 0)", "2 * stddev_samp(dt) / nullif(avg(dt), 0)",
     "jitter_cv"),
    # a relative metric (read over the dataset's ranges) beside others that are reused
    ("coverage/action_entropy_bits_per_dim.py", "return dataset_range_entropy(",
     "return 2 * dataset_range_entropy(", "action_entropy_bits_per_dim"),
])
def test_an_edited_definition_is_recomputed_without_a_version_bump(make_dataset, tmp_path, file, old, new, metric):
    root = make_dataset()
    macro_dir = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), macro_dir)
    _, _, before = _open(root, macro_dir=macro_dir)
    _edit(macro_dir / file, old, new)  # the version stays 1
    _, report, after = _open(root, macro_dir=macro_dir)
    assert report.recomputed_columns == [metric]
    assert "definition changed" in report.reasons[metric] and "without a version bump" in report.reasons[metric]
    for ep, row in before.items():
        if row[metric] is not None:
            assert after[ep][metric] == pytest.approx(2 * row[metric])


NEW_PYTHON_METRIC = '''
import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric


@metric(name="path_length", version=1, analyzer="coverage", unit="action units", better="none",
        needs=("action",), description="Sum of the action's step lengths.", citation="arc length")
def path_length(f):
    steps, seg = f.actions.steps
    return sg.total(sg.row_norm(steps), seg, f.n)
'''

NEW_SQL_METRIC = """-- name: last_timestamp
-- version: 1
-- analyzer: temporal
-- grain: episode
-- unit: seconds
-- better: none
-- needs: step_intervals(timestamp)
-- description: The episode's last timestamp.
CREATE OR REPLACE MACRO last_timestamp(timestamp) AS max(timestamp);
"""


def test_a_new_metric_is_one_file(make_dataset, tmp_path):
    root = make_dataset()
    macro_dir = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), macro_dir)
    (macro_dir / "coverage" / "path_length.py").write_text(NEW_PYTHON_METRIC)
    (macro_dir / "temporal" / "last_timestamp.sql").write_text(NEW_SQL_METRIC)
    cat = open_catalog(str(root), macro_dir=macro_dir)
    rows = cat.con.sql("SELECT episode_index, path_length, last_timestamp FROM episode_metrics").fetchall()
    catalog = dict(cat.con.sql("SELECT name, language FROM metrics_catalog").fetchall())
    cat.close()
    assert len(rows) == DUMMY_EPISODES and all(p > 0 and t > 0 for _, p, t in rows)
    assert catalog["path_length"] == "python" and catalog["last_timestamp"] == "sql"
    doc = macros.markdown(macros.scan(macro_dir))
    assert "`path_length`" in doc and "`last_timestamp`" in doc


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


def test_frames_out_of_order_are_read_sorted_with_the_same_values(tmp_path):
    # The frames pass reads without ORDER BY and checks the order; rows that come episode 2, 0, 1
    # (as from files listed out of episode order) make it read again sorted, with the same result.
    import duckdb
    import numpy as np
    import pyarrow as pa

    from calibra.engine import kernels
    from calibra.engine.materialise import PythonPass
    from calibra.metrics.frames import Constants, Options

    rng = np.random.default_rng(0)
    eps = []
    for ep in (2, 0, 1):
        a = np.cumsum(rng.normal(size=(50, 3)), axis=0).astype(np.float32)
        eps.append(pa.table({"episode_index": pa.array([ep] * 50, pa.int64()),
                             "frame_index": pa.array(np.arange(50), pa.int64()),
                             "timestamp": pa.array(np.arange(50) / 10.0),
                             "action": pa.array(list(a), pa.list_(pa.float32())),
                             "state": pa.array(list(a), pa.list_(pa.float32()))}))
    con = duckdb.connect()
    con.register("rows", pa.concat_tables(eps))
    con.execute("CREATE VIEW steps AS SELECT * FROM rows")
    with pytest.raises(kernels.Unordered):
        list(kernels.read_chunks(con, kernels.ROLES, None))
    ldlj = [m for m in macros.scan().values() if m.name == "ldlj"]
    ids, columns = PythonPass(con, kernels.ROLES, Options(fps=10.0)).run(None, ldlj, [], set(), Constants(), False)
    assert ids == [0, 1, 2]
    values = kernels.Column.to_arrow(columns["ldlj"], False).to_pylist()
    by_episode = {ep: t for ep, t in zip((2, 0, 1), eps, strict=True)}
    for ep, value in zip(ids, values, strict=True):
        t = by_episode[ep]
        v, tv = calibra.metrics.velocity(np.array(t["action"].to_pylist()), t["timestamp"].to_numpy())
        assert value == pytest.approx(calibra.metrics.compute_ldlj(v, timestamps=tv))


def test_files_read_a_group_at_a_time_give_the_same_tables(make_dataset, tmp_path, monkeypatch):
    # Many files are read by one query per group of files (DuckDB holds every file's reader state
    # until a scan ends); the values are those of one query over the whole view, to the last bit.
    from calibra.engine import materialise

    root = make_dataset(n_episodes=9, defects={"jerk_spikes": 0.3, "dropped_frames": 0.3}, seed=8)
    cat = open_catalog(str(root), workspace=tmp_path / "whole")
    whole = pq.read_table(cat.folder / "episode_metrics.parquet")
    cat.close()
    groups = []
    real = materialise.PythonPass.scans

    def scans(self):
        found = real(self)
        groups.append(None if found is None else len(found))
        return found

    monkeypatch.setattr(materialise, "FILES_PER_QUERY", 2)
    monkeypatch.setattr(materialise.PythonPass, "scans", scans)
    cat = open_catalog(str(root), workspace=tmp_path / "grouped")
    grouped = pq.read_table(cat.folder / "episode_metrics.parquet")
    cat.close()
    assert groups and all(g == 5 for g in groups)  # 9 episode files, 2 to a query
    assert grouped.column_names == whole.column_names
    assert [c for c in whole.column_names if grouped[c].to_pylist() != whole[c].to_pylist()] == []


def test_many_files_are_read_through_a_glob_that_matches_exactly_them(make_dataset, tmp_path, monkeypatch):
    # A view naming each of 20,000 files held 140 MB in DuckDB; a glob matching just them, almost
    # nothing. The rows are the same; a stray file beside them keeps the files named one by one.
    from calibra.engine import catalog

    root = make_dataset(n_episodes=5, seed=3)
    cat = open_catalog(str(root), workspace=tmp_path / "named")
    named = cat.con.sql("SELECT * FROM steps ORDER BY episode_index, frame_index").fetchall()
    files = cat.info["steps"]["files"]
    cat.close()
    monkeypatch.setattr(catalog, "GLOB_BEYOND_FILES", 1)
    pattern = catalog.files_glob(files)
    assert pattern is not None and pattern.endswith("*.parquet") and "'" not in pattern
    cat = open_catalog(str(root), workspace=tmp_path / "globbed")
    view = cat.con.sql("SELECT sql FROM duckdb_views() WHERE view_name = 'steps'").fetchall()[0][0]
    assert pattern in view and files[0] not in view
    assert cat.con.sql("SELECT * FROM steps ORDER BY episode_index, frame_index").fetchall() == named
    cat.close()
    (Path(files[0]).parent / "stray.parquet").write_bytes(b"not one of the episodes")
    assert catalog.files_glob(files) is None
    monkeypatch.setattr(catalog, "GLOB_BEYOND_FILES", len(files))
    assert catalog.files_glob(files) is None  # as many files as the limit: named


def _without_statistics(files) -> None:
    for f in files:  # as a writer that keeps no statistics leaves them
        pq.write_table(pq.read_table(f), f, write_statistics=False)


def test_the_landing_counts_frames_a_group_of_files_at_a_time_with_the_same_episodes(make_dataset, monkeypatch):
    from calibra.adapters import lerobot

    root = make_dataset(n_episodes=5, defects={"dropped_frames": 0.4}, seed=4)
    _without_statistics(sorted((root / "data").rglob("*.parquet")))  # every file is then read
    whole = lerobot.land(root, str(root)).episodes
    monkeypatch.setattr(lerobot, "FILES_PER_QUERY", 2)  # 5 episode files: three queries
    assert lerobot.land(root, str(root)).episodes.equals(whole)


def test_footer_statistics_stand_for_reading_one_episode_files(make_dataset, monkeypatch):
    # A file of one episode whose footer bounds its rows, times and index is not opened again
    # (0.4 s of a 2,000-file audit); a file without statistics is read, and both give one table.
    from calibra.adapters import lerobot

    root = make_dataset(n_episodes=5, defects={"dropped_frames": 0.4, "jitter": 0.3}, seed=4)
    files = sorted((root / "data").rglob("*.parquet"))
    read, query = [], lerobot.frames_query
    monkeypatch.setattr(lerobot, "frames_query", lambda sql, some: read.extend(some) or query(sql, some))
    from_footers = lerobot.land(root, str(root))
    assert read == []
    _without_statistics(files[1:2])
    mixed = lerobot.land(root, str(root))
    assert read == files[1:2]
    _without_statistics(files)
    from_rows = lerobot.land(root, str(root))
    assert from_footers.episodes.drop_columns("source_key").equals(from_rows.episodes.drop_columns("source_key"))
    assert mixed.episodes.drop_columns("source_key").equals(from_rows.episodes.drop_columns("source_key"))
    assert [f.message for f in from_footers.findings] == [f.message for f in from_rows.findings]


def test_files_of_one_schema_share_one_schema_object(tmp_path):
    # 20,000 files' copies of one schema held 87 MB at a 10 M-frame landing: equal schemas are one.
    from calibra.adapters.lerobot import read_schemas

    root = write_lerobot_v21(simulate_dataset(4, 20, 3, 30.0, seed=1), tmp_path / "ds")
    files = sorted((root / "data").rglob("*.parquet"))
    (tmp_path / "broken.parquet").write_bytes(b"not parquet")
    results = read_schemas([*files, tmp_path / "broken.parquet"])
    schemas = [s for s, _, _ in results[:-1]]
    assert len(files) == 4 and all(s is schemas[0] for s in schemas)
    assert results[-1][0] is None and results[-1][1]


def test_the_signature_is_stored_as_float32_and_equals_the_float64_definition(tmp_path, home):
    from calibra.metrics import compute_signature

    eps = simulate_dataset(3, 40, 4, 30.0, seed=2)
    root = write_lerobot_v21(eps, tmp_path / "ds")
    with calibra.open(str(root), workspace=home) as ds:
        table = ds.sql("SELECT episode_index, action_signature, typeof(action_signature) AS kind "
                       "FROM episode_features ORDER BY episode_index")
    assert set(table["kind"].to_list()) == {"FLOAT[]"}
    for ep, row in zip(eps, table["action_signature"].to_list(), strict=True):
        assert np.allclose(row, compute_signature(ep.action), rtol=1e-6)


def test_vector_results_wait_on_disk_and_leave_nothing_behind(make_dataset, monkeypatch):
    # The frames pass writes each chunk's vector results (signature, moments) to an unnamed file
    # in the workspace and maps them back: the features equal the one-episode definition, and the
    # workspace holds no scratch file afterwards.
    from calibra.engine import kernels, materialise
    from calibra.metrics import compute_signature

    monkeypatch.setattr(kernels, "CHUNK_FRAMES", 160)  # several chunks, so several spilled parts
    kept = []
    original = materialise._Spill.keep

    def keep(self, column):
        out = original(self, column)
        kept.append(isinstance(out.values, np.memmap))
        return out

    monkeypatch.setattr(materialise._Spill, "keep", keep)
    root = make_dataset()
    cat = open_catalog(str(root))
    signatures = dict(cat.con.sql("SELECT episode_index, action_signature FROM episode_features").fetchall())
    folder = cat.folder
    cat.close()
    assert any(kept)
    for ep, path in enumerate(sorted(root.glob("data/*/*.parquet"))):
        action = np.array(pq.read_table(path)["action"].to_pylist())
        np.testing.assert_allclose(signatures[ep], compute_signature(action), rtol=1e-6, atol=1e-6)
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith("tmp")) == []
