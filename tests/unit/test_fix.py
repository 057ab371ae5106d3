"""calibra fix on generated LeRobot data whose meta/ was broken on purpose: the findings go, the
totals, lengths, index and stats come from the data, dropped episodes are re-indexed, --in-place
keeps the original whole, and bad input is one line with exit 3."""

import json

import numpy as np
import pyarrow.parquet as pq
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.conftest import plant_nan

runner = CliRunner()


def _break_meta(root):
    """Totals from a bigger dataset, a wrong episode length and stats from other data."""
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info.update(total_episodes=50, total_frames=99999, splits={"train": "0:50"})
    info_path.write_text(json.dumps(info))
    lines = (root / "meta" / "episodes.jsonl").read_text().splitlines()
    first = json.loads(lines[0])
    first["length"] += 7
    (root / "meta" / "episodes.jsonl").write_text("\n".join([json.dumps(first), *lines[1:]]) + "\n")
    stats = {"action": {"min": [-9.0] * 6, "max": [9.0] * 6, "mean": [0.0] * 6, "std": [1.0] * 6, "count": [1]}}
    (root / "meta" / "stats.json").write_text(json.dumps(stats))


def _fix(args):
    result = runner.invoke(app, ["fix", *map(str, args), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def _frames(root):
    return [pq.read_table(p) for p in sorted((root / "data").rglob("*.parquet"))]


def test_fix_rewrites_what_the_data_contradicts(make_dataset, tmp_path):
    root = make_dataset(n_episodes=6, seed=31)
    _break_meta(root)
    out = tmp_path / "fixed"
    summary = _fix([root, "--out", out])
    before = {f["check"]: f["before"] for f in summary["findings"]}
    assert before["metadata"] >= 2 and before["episode_length"] == 1 and before["stats_json"] >= 1
    assert all(f["after"] == 0 for f in summary["findings"]), summary["findings"]
    info = json.loads((out / "meta" / "info.json").read_text())
    n = sum(t.num_rows for t in _frames(out))
    assert info["total_episodes"] == 6 and info["total_frames"] == n and info["splits"] == {"train": "0:6"}
    assert summary["info_json"]["total_frames"] == {"before": 99999, "after": n}
    lengths = [json.loads(line)["length"] for line in (out / "meta" / "episodes.jsonl").read_text().splitlines()]
    assert sum(lengths) == n
    actions = np.concatenate([np.array(t["action"].to_pylist()) for t in _frames(out)])
    stats = json.loads((out / "meta" / "stats.json").read_text())["action"]
    np.testing.assert_allclose(stats["max"], actions.max(axis=0), rtol=1e-6)
    np.testing.assert_allclose(stats["mean"], actions.mean(axis=0), rtol=1e-5)
    index = np.concatenate([t["index"].to_numpy() for t in _frames(out)])
    assert (index == np.arange(n)).all()
    assert json.loads((root / "meta" / "info.json").read_text())["total_frames"] == 99999  # the source is untouched


def test_dropped_episodes_are_gone_and_the_rest_reindexed(make_dataset, tmp_path):
    root = make_dataset(n_episodes=6, seed=32)
    plant_nan(root, episode=4, frame=3, dim=1)
    out = tmp_path / "fixed"
    summary = _fix([root, "--out", out, "--drop-episodes", "1", "--drop-flagged", "critical"])
    assert [d["episode_index"] for d in summary["episodes_dropped"]] == [1, 4]
    assert "nan_count" in summary["episodes_dropped"][1]["why"]
    assert summary["episode_map"] == {"0": 0, "2": 1, "3": 2, "5": 3}
    episodes = sorted({int(e) for t in _frames(out) for e in t["episode_index"].to_pylist()})
    assert episodes == [0, 1, 2, 3]
    source_ep2 = pq.read_table(next(root.rglob("episode_000002.parquet")))
    fixed_ep1 = pq.read_table(next(out.rglob("episode_000001.parquet")))
    assert source_ep2["action"].to_pylist() == fixed_ep1["action"].to_pylist()


def test_in_place_keeps_the_original_whole_as_the_backup(make_dataset, tmp_path):
    root = make_dataset(n_episodes=4, seed=33)
    _break_meta(root)
    original = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    backup = tmp_path / "backup"
    summary = _fix([root, "--in-place", "--backup", backup])
    assert summary["backup"] == str(backup) and summary["path"] == str(root)
    assert summary["findings"] and all(f["after"] == 0 for f in summary["findings"])  # audited afresh
    assert {p.relative_to(backup): p.read_bytes() for p in backup.rglob("*") if p.is_file()} == original
    assert json.loads((root / "meta" / "info.json").read_text())["total_episodes"] == 4
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folder left


def test_bad_input_is_one_line_and_exit_3(make_dataset, tmp_path):
    root = make_dataset(n_episodes=3, seed=34)
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "x").write_text("x")
    cases = [
        (["--out", str(taken)], "exists and is not empty"),
        (["--out", str(tmp_path / "a"), "--drop-episodes", "9"], "--drop-episodes 9: no such episode"),
        (["--out", str(tmp_path / "b"), "--drop-episodes", "0,1,2"], "would drop all 3 episodes"),
    ]
    for args, message in cases:
        result = runner.invoke(app, ["fix", str(root), *args])
        assert result.exit_code == 3, result.output
        assert message in result.output and "Traceback" not in result.output
        assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    result = runner.invoke(app, ["fix", str(root), "--in-place", "--backup", str(root / "inside")])
    assert result.exit_code == 3 and "the backup must sit outside it" in result.output
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    usage = (["--in-place", "--out", str(tmp_path / "c")], [], ["--out", str(tmp_path / "d"), "--drop-flagged", "x"])
    for args in usage:
        result = runner.invoke(app, ["fix", str(root), *args])
        assert result.exit_code != 0 and "Traceback" not in result.output


def test_an_interrupted_fix_leaves_the_source_and_no_output(make_dataset, tmp_path, monkeypatch):
    from calibra.transforms import fix

    root = make_dataset(n_episodes=3, seed=35)
    original = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(fix, "_manifest", interrupted)
    for args in (["--out", str(tmp_path / "fixed")], ["--in-place", "--backup", str(tmp_path / "backup")]):
        assert runner.invoke(app, ["fix", str(root), *args]).exit_code != 0
        assert {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()} == original
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([root.name, "calibra_home"])


def test_fix_adds_the_bookkeeping_columns_a_recorder_left_out(make_dataset, tmp_path):
    root = make_dataset(n_episodes=3, seed=36)
    for p in (root / "data").rglob("*.parquet"):
        t = pq.read_table(p)
        pq.write_table(t.drop_columns([c for c in ("index", "task_index") if c in t.column_names]), p)
    info = json.loads((root / "meta" / "info.json").read_text())
    for name in ("index", "task_index"):
        info["features"].pop(name, None)
    (root / "meta" / "info.json").write_text(json.dumps(info))
    out = tmp_path / "fixed"
    _fix([root, "--out", out, "--to-version", "v3.0"])
    t = pq.read_table(next((out / "data").rglob("*.parquet")))
    written = json.loads((out / "meta" / "info.json").read_text())
    assert (t["index"].to_numpy() == np.arange(t.num_rows)).all()
    assert set(t["task_index"].to_pylist()) <= set(range(written["total_tasks"]))
    features = written["features"]
    assert {"index", "task_index", "timestamp", "frame_index", "episode_index"} <= set(features)
