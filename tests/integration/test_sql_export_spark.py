"""`calibra sql --dialect spark` on a local pyspark: the exported step_intervals view and every
exported SQL metric, run by Spark over a real dataset's clock, give DuckDB's values episode by
episode (and camera_lag_std, which no real set can exercise, on generated camera timestamps)."""

import math
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import calibra
from calibra.engine import macros as registry
from calibra.engine.dialects import export
from tests.conftest import shared_path

pytestmark = pytest.mark.integration
pyspark = pytest.importorskip("pyspark", reason="pyspark is not installed (pip install 'calibra-robotics[spark]'; "
                                                "the dev extra and .ci/run install it)")
if shutil.which("java") is None:
    pytest.skip("Spark needs Java on PATH (these machines have Java 17)", allow_module_level=True)

# One rate each (the exported view declares one): real wall-clock timestamps, and recorder ones.
DATASETS = ["lerobot_v21_so101_bimanual_cloth", "lerobot_v21_unitree_g1_inspire",
            "isaaclab_hdf5_franka_stack_cube/datasets/dataset.hdf5"]


@pytest.fixture(scope="module")
def spark(tmp_path_factory):
    from pyspark.sql import SparkSession

    warehouse = tmp_path_factory.mktemp("spark_warehouse")
    session = (SparkSession.builder.master("local[2]").appName("calibra-sql-export")
               .config("spark.sql.warehouse.dir", str(warehouse)).config("spark.ui.enabled", "false")
               .config("spark.sql.shuffle.partitions", "2").getOrCreate())
    session.sparkContext.setLogLevel("ERROR")
    yield session
    session.stop()


def _spark_metrics(spark, steps: pa.Table, fps: float, folder) -> dict[str, dict[int, float]]:
    path = folder / "steps.parquet"
    pq.write_table(steps, path)
    spark.sql("DROP VIEW IF EXISTS step_intervals")
    spark.sql("DROP TABLE IF EXISTS steps")
    spark.read.parquet(str(path)).write.saveAsTable("steps")
    statements = export(registry.scan(), "spark", fps)
    assert all(e.sql for e in statements), [(e.name, e.why) for e in statements if not e.sql]
    view, *metrics = statements
    spark.sql(view.sql)
    return {e.name: {r["episode_index"]: r[e.name] for r in spark.sql(e.sql).collect()} for e in metrics}


def _same(a, b) -> bool:
    if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
        return (a is None or math.isnan(a)) and (b is None or (isinstance(b, float) and math.isnan(b)))
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


@pytest.mark.parametrize("name", DATASETS)
def test_spark_gives_duckdbs_values_on_a_real_dataset(name, spark, tmp_path):
    with calibra.open(shared_path(name)) as ds:
        fps = ds.info["fps"]
        steps = ds.sql("SELECT episode_index, frame_index, timestamp, camera_timestamps::DOUBLE[] AS camera_timestamps "
                       "FROM steps").to_arrow()
        sql_metrics = [n for n, m in registry.scan().items() if not m.is_python]
        duck = ds.sql(f"SELECT episode_index, {', '.join(sql_metrics)} FROM episode_metrics").to_dicts()
    got = _spark_metrics(spark, steps, fps, tmp_path)
    assert set(got) == set(sql_metrics)
    wrong = [(m, r["episode_index"], r[m], got[m].get(r["episode_index"])) for r in duck for m in sql_metrics
             if not _same(r[m], got[m].get(r["episode_index"]))]
    assert not wrong, wrong[:10]
    assert any(r["n_frames"] for r in duck)


def test_spark_gives_duckdbs_camera_lag(spark, tmp_path):
    import duckdb

    rng = np.random.default_rng(3)
    t = np.arange(40) / 20.0
    cams = [list(ts + rng.normal(0.01, 0.004, 2)) for ts in t]
    steps = pa.table({"episode_index": pa.array([0] * 20 + [1] * 20, pa.int64()),
                      "frame_index": pa.array(list(range(20)) * 2, pa.int64()), "timestamp": pa.array(t),
                      "camera_timestamps": pa.array(cams, pa.list_(pa.float64()))})
    got = _spark_metrics(spark, steps, 20.0, tmp_path)["camera_lag_std"]
    con = duckdb.connect()
    con.register("steps", steps)
    view, *metrics = export(registry.scan(), "duckdb", 20.0)
    con.execute(view.sql)
    duck = dict(con.sql(next(e.sql for e in metrics if e.name == "camera_lag_std")).fetchall())
    assert duck.keys() == got.keys() and all(_same(duck[e], got[e]) for e in duck) and duck[0] > 0
