"""calibra prune and --export on generated datasets."""

import json
import os
import shutil

import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.coreset.prune import STRATEGIES
from calibra.coreset.quality import Thresholds


def _prune(args):
    result = CliRunner().invoke(app, ["prune", *args, "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _planted(root, kind):
    manifest = json.loads((root / "calibra_defects.json").read_text())
    return {int(ep): e for ep, e in manifest.items() if kind in e["defects"]}


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_keeps_the_asked_share_of_the_pool(make_dataset, strategy, tmp_path):
    root = make_dataset(n_episodes=20, seed=12)
    out = tmp_path / "coreset.json"
    data = _prune([str(root), "--keep", "0.3", "--strategy", strategy, "--out", str(out)])
    assert json.loads(out.read_text())["keep_episode_ids"] == data["keep_episode_ids"]
    kept, failed, pruned = (set(data[k]) for k in ("keep_episode_ids", "quality_fail_ids", "diversity_pruned_ids"))
    assert len(kept) == min(6, 20 - len(failed)) and not kept & failed and not kept & pruned
    assert kept | failed | pruned == set(range(20))
    s = data["summary"]
    assert s["original"] == 20 and s["coreset"] + s["quality_failures"] + s["diversity_pruned"] == 20
    for key in ("strategy", "parameters", "fingerprint", "calibra_version", "episodes"):
        assert key in data
    assert all({"quality", "diversity"} <= set(e) for e in data["episodes"])


def test_the_coreset_is_a_table_of_the_workspace(make_dataset):
    root = make_dataset(n_episodes=12, seed=13)
    data = _prune([str(root), "--keep", "0.5"])
    result = CliRunner().invoke(app, ["query", str(root), "SELECT episode_index FROM coreset WHERE decision = 'keep' "
                                                          "ORDER BY episode_index", "--format", "json"])
    assert result.exit_code == 0, result.output
    assert [r["episode_index"] for r in json.loads(result.stdout)] == data["keep_episode_ids"]


def test_the_filter_runs_only_when_corruption_is_detected(make_dataset):
    dirty = make_dataset(n_episodes=20, defects={"dropped_frames": 0.3}, seed=14)
    data = _prune([str(dirty), "--keep", "0.5"])
    assert data["quality_filter"]["applied"] and data["regime"]["corruption_detected"]
    assert set(_planted(dirty, "dropped_frames")) <= set(data["quality_fail_ids"])
    clean = make_dataset(n_episodes=20, defects={}, seed=15)
    data = _prune([str(clean), "--keep", "0.5"])
    assert not data["quality_filter"]["applied"] and data["quality_fail_ids"] == []
    assert "diversity only" in data["quality_filter"]["why"]
    forced = _prune([str(clean), "--keep", "0.5", "--quality-filter", "--max-spike-rate", "0.0"])
    assert forced["quality_filter"]["applied"] and forced["quality_fail_ids"]


def test_diversity_keeps_one_of_each_near_duplicate_pair(make_dataset):
    root = make_dataset(n_episodes=30, defects={"near_duplicate": 0.2}, seed=16)
    data = _prune([str(root), "--keep", "0.3", "--no-quality-filter"])
    kept = set(data["keep_episode_ids"])
    pairs = [(ep, e["detail"]["near_duplicate"]["of_episode"]) for ep, e in _planted(root, "near_duplicate").items()]
    assert pairs and not [p for p in pairs if set(p) <= kept]


def test_quality_only_keeps_the_best_scored(make_dataset):
    root = make_dataset(n_episodes=16, seed=17)
    data = _prune([str(root), "--keep", "0.25", "--quality-only"])
    quality = {e["episode_index"]: e["quality"] for e in data["episodes"]}
    kept = data["keep_episode_ids"]
    others = [q for e, q in quality.items() if e not in kept and e not in data["quality_fail_ids"]]
    assert min(quality[e] for e in kept) >= max(others)


def test_policy_weighting_and_bad_flags(make_dataset):
    root = make_dataset(n_episodes=16, seed=18)
    data = _prune([str(root), "--keep", "0.3", "--policy", "gr00t"])
    assert "entropy-weighted for gr00t" in data["method"]
    for args in (["--keep", "1.5"], ["--strategy", "magic"], ["--policy", "rt1"]):
        assert CliRunner().invoke(app, ["prune", str(root), *args]).exit_code == 3, args


def test_default_length_threshold_is_half_the_median():
    assert Thresholds().as_params(300)["min_length"] == 150
    assert Thresholds(min_length=20).as_params(300)["min_length"] == 20


@pytest.mark.parametrize("version", ["v2.1", "v3.0"])
def test_export_writes_a_dataset_that_lands_to_the_kept_episodes(make_dataset, tmp_path, version):
    root = make_dataset(n_episodes=12, seed=19)
    out = tmp_path / f"export_{version}"
    data = _prune([str(root), "--keep", "0.5", "--export", str(out), "--export-version", version,
                   "--no-quality-filter"])
    kept = data["keep_episode_ids"]
    assert data["export"]["n_episodes"] == len(kept)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == version and info["total_episodes"] == len(kept)
    with calibra.open(root) as ds:
        source = {r["episode_index"]: r for r in ds.sql("SELECT episode_index, n_frames, ldlj, jitter_cv "
                                                         "FROM episode_metrics").to_dicts()}
    with calibra.open(out) as ds:
        assert ds.info["format_version"] == version
        exported = ds.sql("SELECT episode_index, n_frames, ldlj, jitter_cv FROM episode_metrics "
                          "ORDER BY episode_index").to_dicts()
        findings = ds.sql('SELECT "check", severity FROM findings').to_dicts()
    assert [r["episode_index"] for r in exported] == list(range(len(kept)))
    for new, old in enumerate(kept):  # re-indexed in order, the frames untouched
        for metric in ("n_frames", "ldlj", "jitter_cv"):
            assert exported[new][metric] == pytest.approx(source[old][metric]), (old, metric)
    assert not [f for f in findings if f["severity"] in ("critical", "warning")]  # meta/ agrees with the data
    stats = json.loads((out / "meta" / "stats.json").read_text())
    assert len(stats["action"]["mean"]) == 7


def test_export_refuses_a_non_empty_folder(make_dataset, tmp_path):
    root = make_dataset(n_episodes=6)
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = CliRunner().invoke(app, ["prune", str(root), "--export", str(out)])
    assert result.exit_code == 3 and "not empty" in result.stderr
    assert (out / "keep.txt").read_text() == "mine"


def test_lerobot_doctor_finds_the_export_compliant(make_dataset, tmp_path):
    import os
    import subprocess

    doctor = os.environ.get("LEROBOT_DOCTOR") or shutil.which("lerobot-doctor")
    if doctor is None:
        pytest.skip("lerobot-doctor is not installed (set LEROBOT_DOCTOR; .ci/run does)")
    root = make_dataset(n_episodes=10, seed=20)
    for version in ("v2.1", "v3.0"):
        out = tmp_path / f"doc_{version}"
        _prune([str(root), "--keep", "0.5", "--export", str(out), "--export-version", version])
        report = json.loads(subprocess.run([doctor, "check", str(out), "--json"], capture_output=True, text=True,
                                           timeout=600).stdout)
        fails = [m["message"] for c in report["checks"] for m in c["messages"] if m["severity"] == "FAIL"]
        assert fails == [], (version, fails)


@pytest.mark.parametrize("version", ["v2.1", "v3.0"])
def test_export_links_each_kept_episodes_video(make_dataset, tmp_path, version):
    import pyarrow.parquet as pq

    root = make_dataset(n_episodes=8, seed=21)
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    key = "observation.images.top"
    info["features"][key] = {"dtype": "video", "shape": [8, 8, 3], "names": ["height", "width", "channels"]}
    info["video_path"] = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
    info_path.write_text(json.dumps(info))
    for ep in range(8):
        video = root / "videos" / "chunk-000" / key / f"episode_{ep:06d}.mp4"
        video.parent.mkdir(parents=True, exist_ok=True)
        video.write_bytes(f"video of episode {ep}".encode())
    out = tmp_path / "export"
    data = _prune([str(root), "--keep", "0.5", "--export", str(out), "--export-version", version])
    kept = data["keep_episode_ids"]
    assert data["export"]["videos_linked"] == len(kept)
    for new, old in enumerate(kept):
        if version == "v2.1":
            video = out / "videos" / "chunk-000" / key / f"episode_{new:06d}.mp4"
        else:
            video = out / "videos" / key / "chunk-000" / f"file-{new:03d}.mp4"
        assert video.read_bytes() == f"video of episode {old}".encode()
    if version == "v3.0":
        meta = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
        assert [m[f"videos/{key}/file_index"] for m in meta] == list(range(len(kept)))
        assert all(m[f"videos/{key}/from_timestamp"] == 0.0 for m in meta)


def test_a_coreset_of_another_format_exports_as_lerobot_v30(tmp_path):
    import numpy as np

    pytest.importorskip("h5py", reason="the hdf5 extra is not installed")
    from calibra.synth import hdf5_writer, simulate_dataset

    episodes = simulate_dataset(10, 60, 5, 50.0, seed=22, defects={})
    source = hdf5_writer.write_robomimic(episodes, tmp_path / "demos.hdf5", fps=50.0)
    out = tmp_path / "as_lerobot"
    data = _prune([str(source), "--keep", "0.5", "--export", str(out)])
    assert data["export"]["codebase_version"] == "v3.0"
    with calibra.open(out) as ds:
        assert ds.info["format"] == "lerobot" and ds.info["fps"] == 50.0
        actions = ds.sql("SELECT episode_index, list(action ORDER BY frame_index) AS a FROM steps "
                         "GROUP BY episode_index ORDER BY episode_index")["a"].to_list()
    for new, old in enumerate(data["keep_episode_ids"]):
        np.testing.assert_array_equal(np.array(actions[new], np.float32), episodes[old].action)


def test_diagnose_regime_is_python_api(make_dataset):
    with calibra.open(make_dataset(n_episodes=10, defects={"dropped_frames": 0.3}, seed=23)) as ds:
        regime = ds.diagnose_regime()
    assert regime["regime"] in ("LOW", "MODERATE", "HIGH") and regime["corruption_detected"]
    assert regime["recommended"]["quality_filter"] and regime["explanation"]


LEROBOT_PYTHON = os.environ.get("LEROBOT_PYTHON")  # a Python with lerobot (and torch) installed
LOAD_LAST_FRAME = """
import sys
from lerobot.datasets.lerobot_dataset import LeRobotDataset
ds = LeRobotDataset(repo_id="calibra/export", root=sys.argv[1])
item = ds[len(ds) - 1]
print(len(ds), ds.num_episodes, int(item["episode_index"]), item["task"])
"""


@pytest.mark.skipif(LEROBOT_PYTHON is None, reason="LeRobot's loader needs torch and torchvision, too heavy for CI: "
                                                   "set LEROBOT_PYTHON to a Python with lerobot installed")
def test_lerobots_own_loader_reads_the_v30_export(make_dataset, tmp_path):
    import subprocess

    root = make_dataset(n_episodes=10, seed=24)
    out = tmp_path / "for_lerobot"
    data = _prune([str(root), "--keep", "0.5", "--export", str(out), "--export-version", "v3.0"])
    p = subprocess.run([LEROBOT_PYTHON, "-c", LOAD_LAST_FRAME, str(out)], capture_output=True, text=True,
                       timeout=600, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert p.returncode == 0, p.stderr[-2000:]
    frames, episodes, last, task = p.stdout.split(maxsplit=3)
    assert int(frames) == data["export"]["n_frames"] and int(episodes) == int(last) + 1 == len(data["keep_episode_ids"])
    assert task.strip()
