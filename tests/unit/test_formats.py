"""HDF5, RLDS and MCAP sources, written by each format's own library with known values.

The landed steps must equal the source to the last float, timestamps included; the same episodes
written in every format must give the same metrics; images must never be read.
"""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import calibra
from calibra.engine import landing
from calibra.errors import BadInput
from calibra.synth import hdf5_writer, mcap_writer, rlds_writer, simulate_dataset, write_lerobot_v21

pytest.importorskip("h5py", reason="the hdf5 extra is not installed")
pytest.importorskip("tensorflow_datasets", reason="the rlds extra is not installed")
pytest.importorskip("mcap_ros2", reason="the mcap extra is not installed")

FPS = 50.0
DIM = 6
GRIPPER = [DIM - 1]


@pytest.fixture
def episodes():
    eps = simulate_dataset(6, 50, DIM, FPS, seed=4, defects={})
    for ep in eps:  # HDF5 and RLDS store no clock: give every format the same on-grid one
        ep.timestamp = np.arange(len(ep.action)) / FPS
    return eps


def _write(kind: str, eps, root: Path, image: bool = False) -> tuple[Path, dict]:
    """The source path and the options that read it."""
    if kind == "robomimic":
        return hdf5_writer.write_robomimic(eps, root / "demos.hdf5", fps=FPS,
                                           image_shape=(8, 8, 3) if image else None), {}
    if kind == "aloha":
        return hdf5_writer.write_aloha(eps, root / "aloha", image_shape=(8, 8, 3) if image else None), {"fps": FPS}
    if kind == "tfds":
        return rlds_writer.write_tfds(eps, root / "tfds" / "1.0.0", image_shape=(8, 8, 3) if image else None), \
            {"fps": FPS}
    if kind == "mcap":
        return mcap_writer.write_bag(eps, root / "demos.mcap", image_shape=(4, 4) if image else None), \
            {"split_gap_s": 1.0}
    raise AssertionError(kind)


FORMATS = ("robomimic", "aloha", "tfds", "mcap")


def _landed_steps(ds) -> dict[int, dict[str, np.ndarray]]:
    files = ds.info["steps"]["files"]
    assert all(Path(f).parent == ds.workspace / "steps" for f in files)
    table = pq.read_table(files)
    out = {}
    for ep in sorted(set(table["episode_index"].to_pylist())):
        rows = table.filter(table["episode_index"].to_numpy() == ep).sort_by("frame_index")
        out[ep] = {name: np.array(rows[name].to_pylist()) for name in ("timestamp", "action", "state")}
    return out


@pytest.mark.parametrize("kind", FORMATS)
def test_landed_steps_equal_the_source(kind, episodes, tmp_path):
    source, options = _write(kind, episodes, tmp_path)
    with calibra.open(source, source_options=options) as ds:
        steps = _landed_steps(ds)
        info = ds.info
    assert info["format"] == ("hdf5" if kind in ("robomimic", "aloha") else "rlds" if kind == "tfds" else "mcap")
    assert sorted(steps) == [ep.index for ep in episodes]
    for ep in episodes:
        got = steps[ep.index]
        # float32 sources land as float32, MCAP's float64 as float64: both hold the source's values exactly.
        np.testing.assert_array_equal(got["action"], ep.action.astype(got["action"].dtype))
        np.testing.assert_array_equal(got["state"], ep.state.astype(got["state"].dtype))
        if kind == "mcap":  # log times in ns, from the episode's first frame
            ns = np.round(ep.timestamp * 1e9).astype(np.int64)
            np.testing.assert_array_equal(got["timestamp"], (ns - ns[0]) / 1e9)
        else:
            np.testing.assert_array_equal(got["timestamp"], np.arange(len(ep.action)) / FPS)
    assert info["fps"] == FPS


def test_the_same_episodes_in_every_format_give_the_same_metrics(episodes, tmp_path):
    tables = {}
    sources = {"lerobot": (write_lerobot_v21(episodes, tmp_path / "lerobot", fps=FPS), {})}
    sources.update({kind: _write(kind, episodes, tmp_path) for kind in FORMATS})
    for kind, (source, options) in sources.items():
        with calibra.open(source, source_options=options, gripper_dims=GRIPPER) as ds:
            tables[kind] = ds.sql("SELECT * FROM episode_metrics ORDER BY episode_index")
    base = tables["robomimic"]
    assert base.height == len(episodes)
    for kind, table in tables.items():
        assert table.columns == base.columns, kind
        for column in base.columns:
            a, b = base[column].to_numpy().astype(float), table[column].to_numpy().astype(float)
            if kind == "lerobot":
                # LeRobot stores timestamps as float32: its on-grid clock is off by ~1e-7 s, which
                # reaches every metric that differentiates over time.
                np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-5, err_msg=f"{kind}.{column}")
            else:
                np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12, err_msg=f"{kind}.{column}")


def _corrupt_hdf5_images(path: Path) -> None:
    """Overwrite every stored chunk of each image dataset with garbage: reading one would fail."""
    import h5py

    spans = []
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and "image" in name:
                for i in range(obj.id.get_num_chunks()):
                    info = obj.id.get_chunk_info(i)
                    spans.append((info.byte_offset, info.size))
        f.visititems(visit)
    assert spans
    with open(path, "r+b") as fh:
        for offset, size in spans:
            fh.seek(offset)
            fh.write(b"\x00garbage" * (size // 8) + b"\x00" * (size % 8))


def test_images_are_never_read(episodes, tmp_path):
    import h5py

    robo, _ = _write("robomimic", episodes, tmp_path, image=True)
    aloha, _ = _write("aloha", episodes, tmp_path, image=True)
    _corrupt_hdf5_images(robo)
    for path in aloha.glob("*.hdf5"):
        _corrupt_hdf5_images(path)
    with h5py.File(robo, "r") as f, pytest.raises(OSError):
        f["data/demo_0/obs/agentview_image"][()]  # the damage is real
    tfds_dir, _ = _write("tfds", episodes, tmp_path, image=True)  # its JPEGs are random bytes
    bag, _ = _write("mcap", episodes, tmp_path, image=True)
    clean_tables = {}
    (tmp_path / "clean").mkdir()
    for kind in FORMATS:
        source, options = _write(kind, episodes, tmp_path / "clean")
        with calibra.open(source, source_options=options, gripper_dims=GRIPPER) as ds:
            clean_tables[kind] = ds.sql("SELECT * FROM episode_metrics ORDER BY episode_index")
    for kind, source, options in (("robomimic", robo, {}), ("aloha", aloha, {"fps": FPS}),
                                  ("tfds", tfds_dir, {"fps": FPS}), ("mcap", bag, {"split_gap_s": 1.0})):
        with calibra.open(source, source_options=options, gripper_dims=GRIPPER) as ds:
            assert ds.info["image_columns"], kind
            assert not any("image" in c for c in ds.info["steps"]["extra_columns"]), kind
            table = ds.sql("SELECT * FROM episode_metrics ORDER BY episode_index")
        assert table.equals(clean_tables[kind]), kind


def test_mcap_episodes_split_by_gap_marker_topic_or_bag(episodes, tmp_path):
    bag = mcap_writer.write_bag(episodes, tmp_path / "all.mcap", marker_topic="/episode_start")
    with calibra.open(bag) as ds:
        assert ds.info["n_episodes"] == 1  # one bag, one episode, unless told where to split
    with calibra.open(bag, source_options={"split_gap_s": 1.0}) as ds:
        assert ds.info["n_episodes"] == len(episodes)
    with calibra.open(bag, source_options={"split_topic": "/episode_start"}) as ds:
        lengths = ds.sql("SELECT n_frames FROM episodes ORDER BY episode_index")["n_frames"].to_list()
    assert lengths == [len(ep.action) for ep in episodes]
    folder = tmp_path / "bags"
    folder.mkdir()
    for ep in episodes:
        mcap_writer.write_bag([ep], folder / f"episode_{ep.index:03d}.mcap")
    with calibra.open(folder) as ds:
        assert ds.info["n_episodes"] == len(episodes)
        assert ds.sql("SELECT source_file FROM episodes ORDER BY episode_index")["source_file"].to_list() == \
            [f"episode_{ep.index:03d}.mcap" for ep in episodes]


def test_mcap_bags_naming_joints_in_another_order_land_in_the_first_bags_order(episodes, tmp_path):
    folder = tmp_path / "bags"
    folder.mkdir()
    width = episodes[0].state.shape[1]
    for ep, order in zip(episodes[:3], (None, list(range(width))[::-1], [1, 0, *range(2, width)]), strict=True):
        mcap_writer.write_bag([ep], folder / f"episode_{ep.index:03d}.mcap", joint_order=order, velocity=True)
    with calibra.open(folder) as ds:
        rows = ds.sql("SELECT episode_index, state, velocity FROM steps ORDER BY episode_index, frame_index")
    for ep in episodes[:3]:
        mine = rows.filter(rows["episode_index"] == ep.index)
        state = np.array(mine["state"].to_list())
        assert np.allclose(state, ep.state, atol=1e-6)  # every bag's joints in the first bag's order
        assert np.allclose(np.array(mine["velocity"].to_list()), 10 * state)  # velocity reordered with them


def test_robomimic_state_choice_and_findings(episodes, tmp_path):
    path = hdf5_writer.write_robomimic(episodes, tmp_path / "demos.hdf5", fps=None)
    with calibra.open(path) as ds:
        assert ds.info["state_key"] == "obs/joint_pos"
        assert ds.info["fps"] == 20.0  # robosuite's default, said in a finding
        checks = set(ds.sql('SELECT "check" FROM findings')["check"].to_list())
        assert "fps_unknown" in checks
        assert "obs.joint_vel" in ds.info["steps"]["extra_columns"]
    with calibra.open(path, state_key="joint_vel", source_options={"fps": 10}) as ds:
        assert ds.info["state_key"] == "obs/joint_vel"
        assert ds.info["fps"] == 10.0
    with calibra.open(path, source_options={"obs_key_pos": "joint_pos", "obs_key_quat": "joint_vel"}) as ds:
        assert ds.info["state_dim"] == 2 * DIM


def test_changed_hdf5_recomputes_only_the_new_demo(episodes, tmp_path):
    import h5py

    path = hdf5_writer.write_robomimic(episodes, tmp_path / "demos.hdf5", fps=FPS)
    with calibra.open(path) as ds:
        assert ds.materialisation["computed_episodes"] == len(episodes)
    extra = simulate_dataset(1, 50, DIM, FPS, seed=9, defects={})[0]
    with h5py.File(path, "a") as f:
        demo = f["data"].create_group("demo_99")
        demo.create_dataset("actions", data=extra.action)
        demo.create_dataset("obs/joint_pos", data=extra.state)
        demo.create_dataset("obs/joint_vel", data=extra.state)
        demo.create_dataset("rewards", data=np.zeros(len(extra.action), np.float32))
    with calibra.open(path) as ds:
        assert ds.info["n_episodes"] == len(episodes) + 1
        report = ds.materialisation
    # Per-episode metrics: one new episode. Dataset-relative ones recompute everywhere, by design.
    assert report["computed_episodes"] >= 1
    assert report["reused_episodes"] >= 1


def test_an_interrupted_landing_leaves_nothing_that_looks_finished(episodes, tmp_path, monkeypatch, home):
    from calibra.adapters import canonical

    path = hdf5_writer.write_robomimic(episodes, tmp_path / "demos.hdf5", fps=FPS)
    real_add = canonical.StepsWriter.add
    calls = {"n": 0}

    def interrupted(self, ep):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        real_add(self, ep)

    monkeypatch.setattr(canonical.StepsWriter, "add", interrupted)
    with pytest.raises(KeyboardInterrupt):
        landing.land(str(path))
    assert list((home / "datasets").iterdir()) == []  # a first landing interrupted leaves no folder at all
    monkeypatch.setattr(canonical.StepsWriter, "add", real_add)
    landed = landing.land(str(path))
    assert landed.info["n_episodes"] == len(episodes)
    assert sorted(p.name for p in landed.folder.iterdir() if p.name.startswith(".")) == []


def test_steps_are_written_in_bounded_row_groups(episodes, tmp_path, monkeypatch):
    from calibra.adapters import canonical

    monkeypatch.setattr(canonical, "ROW_GROUP_FRAMES", 100)
    monkeypatch.setattr(canonical, "FILE_FRAMES", 150)
    path = hdf5_writer.write_robomimic(episodes, tmp_path / "demos.hdf5", fps=FPS)
    with calibra.open(path) as ds:
        files = ds.info["steps"]["files"]
        n = ds.sql("SELECT count(*) AS n FROM steps")["n"][0]
    assert len(files) > 1
    assert all(pq.ParquetFile(f).metadata.row_group(0).num_rows <= 200 for f in files)
    assert n == sum(len(ep.action) for ep in episodes)


def test_format_detection_and_forcing(episodes, tmp_path):
    folder = tmp_path / "mixed"
    folder.mkdir()
    hdf5_writer.write_robomimic(episodes, folder / "demos.hdf5", fps=FPS)
    mcap_writer.write_bag(episodes, folder / "demos.mcap")
    with pytest.raises(BadInput, match="several formats.*--format"):
        calibra.open(folder)
    with calibra.open(folder, source_options={"format": "hdf5"}) as ds:
        assert ds.info["format"] == "hdf5"
    with pytest.raises(BadInput, match="--split-gap-s does not apply"):
        calibra.open(folder / "demos.hdf5", source_options={"split_gap_s": 1.0})
    with pytest.raises(BadInput, match="not a format Calibra reads"):
        calibra.open(folder, source_options={"format": "bag"})


def test_rlds_respects_is_last_and_reports_unended_episodes(episodes, tmp_path):
    folder = rlds_writer.write_tfds(episodes, tmp_path / "tfds")
    with calibra.open(folder, source_options={"fps": FPS}) as ds:
        checks = set(ds.sql('SELECT "check" FROM findings')["check"].to_list())
        tasks = ds.sql("SELECT DISTINCT task FROM episodes")["task"].to_list()
        splits = set(ds.sql("SELECT split FROM episodes")["split"].to_list())
    assert "episode_end" not in checks  # every written episode ends on is_last
    assert set(tasks) <= {ep.task for ep in episodes}
    assert splits == {"train"}
    spec = json.loads((folder / "features.json").read_text())
    assert "steps" in spec["featuresDict"]["features"]
