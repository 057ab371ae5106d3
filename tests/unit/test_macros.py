"""The macro registry (scanning, headers, versions) and the shipped metrics against numpy on
generated data. Real-data equality is in tests/integration/test_real_lerobot.py."""

import json
import math
import shutil
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

import calibra
from calibra.engine import macros
from calibra.engine.open import open_catalog
from calibra.errors import CalibraError
from calibra.resources import data_dir
from tests import reference

SHIPPED = ("n_frames", "jitter_cv", "dropout_rate")


def test_registry_is_built_by_scanning_and_documents_every_macro():
    registry = macros.scan()
    assert set(SHIPPED) <= set(registry)
    for m in registry.values():
        assert m.path.parent.name == m.analyzer
        assert m.path.stem.startswith(m.name)
        assert m.description and m.citation and m.unit
        assert m.better in ("lower", "higher", "none")
        assert len(m.code_hash) == 16
        if not m.is_python:
            assert m.path.suffix == ".sql" and f"MACRO {m.name}(" in m.body
        else:  # a Python metric: its header is its decorator, its file is named after it
            assert m.path.suffix == ".py" and m.view == "frames" and f"def {m.name}(" in m.body


def test_a_python_metrics_code_hash_covers_the_calibra_code_it_uses():
    ldlj = macros.scan()["ldlj"]
    used = {p.name for p in macros.calibra_sources(ldlj.path)}
    assert {"ldlj.py", "segments.py", "kinematics.py", "frames.py"} <= used


def test_highest_version_wins(tmp_path):
    root = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), root)
    v1 = (root / "temporal" / "jitter_cv.sql").read_text()
    (root / "temporal" / "jitter_cv_v2.sql").write_text(v1.replace("-- version: 1", "-- version: 2"))
    assert macros.scan(root)["jitter_cv"].version == 2
    assert macros.scan(root)["jitter_cv"].path.name == "jitter_cv_v2.sql"


@pytest.mark.parametrize("broken, message", [
    ("-- name: x\nSELECT 1;", "lacks"),
    ("-- name: x\n-- version: 1\n-- analyzer: temporal\n-- grain: episode\n-- unit: s\n-- better: lower\n"
     "-- needs: not a view\n-- description: d\nCREATE MACRO x(a) AS a;", "needs"),
    ("-- name: x\n-- version: 1\n-- analyzer: integrity\n-- grain: episode\n-- unit: s\n-- better: lower\n"
     "-- needs: steps(a)\n-- description: d\nCREATE MACRO x(a) AS a;", "analyzer"),
])
def test_bad_headers_are_refused_with_the_file_named(tmp_path, broken, message):
    (tmp_path / "temporal").mkdir()
    path = tmp_path / "temporal" / "x.sql"
    path.write_text(broken)
    with pytest.raises(CalibraError, match=message) as info:
        macros.scan(tmp_path)
    assert str(path) in str(info.value)


def test_metrics_equal_numpy_on_generated_data(make_dataset):
    root = make_dataset(n_episodes=10, seed=3)
    with calibra.open(root) as ds:
        rows = {r["episode_index"]: r for r in ds.sql("SELECT * FROM episode_metrics").to_dicts()}
        files = [p for p in (root / "data").rglob("*.parquet")]
        expected = reference.frames_by_episode(files, ds.info["fps"])
    assert set(rows) == set(expected)
    for ep, e in expected.items():
        assert rows[ep]["n_frames"] == e["timestamp"].size
        assert math.isclose(rows[ep]["jitter_cv"], reference.jitter_cv(e["timestamp"]), rel_tol=1e-6)
        assert math.isclose(rows[ep]["dropout_rate"], reference.dropout_rate(e["timestamp"], 50.0),
                            rel_tol=1e-9, abs_tol=1e-12)


def _planted(root, kind):
    manifest = json.loads((root / "calibra_defects.json").read_text())
    return {int(ep) for ep, entry in manifest.items() if kind in entry["defects"]}


@pytest.mark.parametrize("kind, metric", [("dropped_frames", "dropout_rate"), ("timestamp_jitter", "jitter_cv")])
def test_planted_defects_move_their_metric_on_their_episodes_only(make_dataset, kind, metric):
    root = make_dataset(n_episodes=20, defects={kind: 0.25}, seed=1)
    planted = _planted(root, kind)
    with calibra.open(root) as ds:
        values = dict(ds.sql(f"SELECT episode_index, {metric} FROM episode_metrics").rows())
        flagged = {r[0] for r in ds.sql("SELECT episode_index FROM flags WHERE metric = $m",
                                        {"m": metric}).rows()}
    clean = [v for ep, v in values.items() if ep not in planted]
    assert len(planted) == 5
    assert min(values[ep] for ep in planted) > 3 * max(clean) + 1e-3
    assert flagged == planted


def test_camera_lag_reads_per_camera_timestamp_columns(make_dataset):
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    root = make_dataset(n_episodes=4)
    with calibra.open(root) as ds:
        assert ds.sql("SELECT count(camera_lag_std) AS n FROM episode_metrics")["n"][0] == 0  # no cameras: NULL
    rng = np.random.default_rng(0)
    for f in root.rglob("*.parquet"):
        t = pq.read_table(f)
        ts = t["timestamp"].to_numpy().astype(np.float64)
        t = t.append_column("observation.images.front.timestamp", pa.array(ts + 0.03))  # constant lag
        t = t.append_column("observation.images.wrist.timestamp", pa.array(ts + rng.normal(0, 0.01, len(ts))))
        pq.write_table(t, f)
    with calibra.open(root) as ds:
        lags = ds.sql("SELECT camera_lag_std FROM episode_metrics")["camera_lag_std"].to_list()
    assert all(0.003 < lag < 0.007 for lag in lags)  # std of the mean of a constant and N(0, 0.01): 0.005


def test_a_python_metric_that_does_not_load_is_named_when_it_runs(make_dataset, tmp_path):
    root = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), root)
    path = root / "smoothness" / "ldlj.py"
    path.write_text(path.read_text().replace("import numpy as np", "import numpy as np\nimport not_a_module"))
    assert "ldlj" in macros.scan(root)  # its header is read without running the file
    with pytest.raises(CalibraError, match="ldlj.py: the metric's Python does not load") as info:
        open_catalog(str(make_dataset(n_episodes=2)), macro_dir=root)
    assert "not_a_module" in str(info.value)
    path.write_text("def ldlj(:\n")
    with pytest.raises(CalibraError, match=r"ldlj.py: the metric's Python does not parse \(line 1"):
        macros.scan(root)


def test_a_header_that_is_not_plain_literals_is_read_by_running_its_file(tmp_path):
    (tmp_path / "temporal").mkdir()
    (tmp_path / "temporal" / "clock_span.py").write_text(
        "from calibra.metrics.define import metric\n"
        "UNIT = 's'\n\n"
        "@metric(name='clock_span', version=1, analyzer='temporal', unit=UNIT, better='none',\n"
        "        needs=('timestamp',), description='last minus first timestamp')\n"
        "def clock_span(f):\n"
        "    return f.t[-1:] - f.t[:1]\n")
    found = macros.scan(tmp_path)["clock_span"]
    assert found.unit == "s" and found.is_python and found.kernel.__name__ == "clock_span"


def test_kernels_asked_for_by_several_threads_at_once_are_whole(tmp_path):
    # The engine's worker threads load a metric's module on first use: none may see it half run.
    root = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), root)
    for path in root.glob("*/*.py"):  # fresh module names: nothing loaded yet
        path.write_text("__import__('time').sleep(0.02)  # a slow import\n" + path.read_text())
    python = [m for m in macros.scan(root).values() if m.is_python]
    start = threading.Barrier(4)

    def kernels():
        start.wait()
        return [m.kernel.__name__ for m in python]

    with ThreadPoolExecutor(4) as pool:
        results = [f.result() for f in [pool.submit(kernels) for _ in range(4)]]
    assert results == [[m.function for m in python]] * 4
