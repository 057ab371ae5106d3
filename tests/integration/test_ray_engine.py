"""--engine ray on a local Ray (2 CPUs): on every real dataset in ../shared/data, the per-episode
and dataset tables equal the embedded engine's; landing on shards (LeRobot files, HDF5 demos, RLDS
files, MCAP bags) is the same landing; a worker killed mid-run is retried and the result is still
the same, with nothing half-written left; without Ray or without a reachable cluster, one line and
exit 3."""

import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.engine import distributed
from tests.conftest import NO_SHARED_DATA, SHARED_DATA, experiment, shared_path

pytestmark = pytest.mark.integration
ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'calibra-robotics[ray]'; the dev extra "
                                        "and .ci/run install it)")


# Every real dataset, read as the shipped reference profiles read it (options included).
REAL = {folder: (options, inside[0] if inside else None)
        for folder, (_, options, _, *inside) in experiment("make_references").DATASETS.items()}
TABLES = ("episode_metrics.parquet", "dataset_metrics.parquet", "episodes.parquet")


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def _land(source, options, workspace, *engine):
    result = CliRunner().invoke(app, ["land", source, *options, "--workspace", str(workspace), "--json", *engine])
    assert result.exit_code == 0, result.output
    return next((Path(workspace) / "datasets").iterdir())


def _tables(folder: Path) -> dict:
    out = {}
    for name in TABLES:
        t = pq.read_table(folder / name)
        out[name] = t.sort_by("episode_index") if "episode_index" in t.column_names else t.sort_by("metric")
    return out


@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason=NO_SHARED_DATA)
@pytest.mark.parametrize("folder", sorted(REAL))
def test_ray_gives_the_embedded_engines_tables(folder, tmp_path):
    options, inside = REAL[folder]
    source = str(SHARED_DATA / folder / inside) if inside else str(SHARED_DATA / folder)
    embedded = _tables(_land(source, options, tmp_path / "embedded"))
    on_ray = _tables(_land(source, options, tmp_path / "ray", "--engine", "ray"))
    for name in TABLES:
        a, b = embedded[name], on_ray[name]
        assert a.column_names == b.column_names, name
        differ = [c for c in a.column_names if a[c].to_pylist() != b[c].to_pylist()]
        assert not differ, (name, differ)  # to the last bit


def test_a_killed_worker_is_retried_and_the_result_is_the_same(make_dataset, tmp_path, monkeypatch):
    root = make_dataset(n_episodes=12, defects={"jerk_spikes": 0.3, "dropped_frames": 0.2}, seed=61)
    embedded = _tables(_land(str(root), [], tmp_path / "embedded"))
    marker = tmp_path / "killed"
    monkeypatch.setenv(distributed.FAULT_ENV, str(marker))
    folder = _land(str(root), [], tmp_path / "ray", "--engine", "ray")
    assert marker.exists()  # a task's worker died (os._exit) and Ray ran the task again
    on_ray = _tables(folder)
    for name in TABLES:
        assert embedded[name].to_pylist() == on_ray[name].to_pylist(), name
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]  # no share or temporary left


def test_bad_engine_input_is_one_line_and_exit_3(make_dataset, tmp_path, monkeypatch):
    root = str(make_dataset(n_episodes=3, seed=62))
    result = CliRunner().invoke(app, ["audit", root, "--workspace", str(tmp_path / "ws"), "--engine", "spark"])
    assert result.exit_code == 3 and "--engine is one of embedded, ray" in result.output, result.output
    assert len(result.output.strip().splitlines()) == 1
    # CALIBRA_RAY_ADDRESS set for a cluster's jobs does not stop an embedded audit
    monkeypatch.setenv("CALIBRA_RAY_ADDRESS", "auto")
    assert CliRunner().invoke(app, ["audit", root, "--workspace", str(tmp_path / "ws")]).exit_code in (0, 1, 2)
    monkeypatch.delenv("CALIBRA_RAY_ADDRESS")
    ray.shutdown()  # a fresh driver: nothing started to fall back on
    try:
        result = CliRunner().invoke(app, ["audit", root, "--engine", "ray", "--address", "127.0.0.1:1",
                                          "--workspace", str(tmp_path / "ws")])
        assert result.exit_code == 3 and "cannot be reached" in result.output, result.output
        monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
        result = CliRunner().invoke(app, ["audit", root, "--engine", "ray", "--workspace", str(tmp_path / "ws")])
        assert result.exit_code == 3 and "pip install 'calibra-robotics[ray]'" in result.output, result.output
    finally:
        monkeypatch.delitem(sys.modules, "ray")
        import ray as reloaded

        reloaded.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)


# (source, its landing options, jobs to a task): LeRobot files and HDF5 demos 7 to a task, RLDS
# TFRecord files and MCAP bags one to a task (these datasets hold two and four).
SHARDED = [("lerobot_v21_unitree_g1_inspire", (), 7), ("lerobot_v30_lingzu_bimanual_open50", (), 7),
           ("lerobot_v21_so101_bimanual_cloth", (), 7), ("isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5", (), 7),
           ("isaaclab_hdf5_franka_stack_cube/datasets", (), 7), ("rlds_bridge_v2_octo_debug", (("fps", 5),), 1),
           ("mcap_franka_fr3_lbx_teach", (), 1)]


@pytest.mark.parametrize(("folder", "options", "per_task"), SHARDED)
def test_landing_on_shards_is_the_same_landing(folder, options, per_task, tmp_path):
    import calibra

    source, options = shared_path(folder), dict(options)
    with calibra.open(source, workspace=tmp_path / "embedded", source_options=options) as ds:
        want = [ds.sql(f"SELECT * FROM {view} ORDER BY ALL").to_arrow() for view in ("episodes", "findings")]
    engine = distributed.RayEngine(files_per_task=per_task).start()
    with calibra.open(source, workspace=tmp_path / "ray", engine=engine, source_options=options) as ds:
        got = [ds.sql(f"SELECT * FROM {view} ORDER BY ALL").to_arrow() for view in ("episodes", "findings")]
    assert all(a.equals(b) for a, b in zip(want, got, strict=True))
    assert engine.mapped >= 2  # the landing's reading did run as tasks
    steps = [sorted((next((tmp_path / w / "datasets").iterdir()) / "steps").glob("*")) for w in ("embedded", "ray")]
    assert [p.name for p in steps[0]] == [p.name for p in steps[1]]
    assert all(pq.read_table(a).equals(pq.read_table(b)) for a, b in zip(*steps, strict=True))  # frame for frame
    assert _tables(next((tmp_path / "ray" / "datasets").iterdir()))["episode_metrics.parquet"].equals(
        _tables(next((tmp_path / "embedded" / "datasets").iterdir()))["episode_metrics.parquet"])
