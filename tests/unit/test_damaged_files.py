"""One unreadable file inside a readable dataset is a finding, not bad input (DESIGN.md)."""

import json

import pyarrow as pa
import pyarrow.parquet as pq
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app


def test_truncated_episode_file_is_a_critical_finding_and_the_rest_audits(make_dataset):
    root = make_dataset(n_episodes=8)
    victim = next(root.rglob("episode_000004.parquet"))
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])  # what a crash during recording leaves
    result = CliRunner().invoke(app, ["audit", str(root), "--json"])
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["dataset"]["n_episodes"] == 7
    critical = [f for f in report["findings"] if f["severity"] == "critical"]
    assert len(critical) == 1 and "episode_000004.parquet" in critical[0]["message"]
    assert any("4" in f["message"] and f["check"] == "missing_episodes" for f in report["findings"])
    assert any("declares 8 episodes" in f["message"] for f in report["findings"])
    assert any(f["check"] == "index_continuity" and "1 gap" in f["message"] for f in report["findings"])


def test_lost_rows_and_stale_stats_are_findings(make_dataset):
    root = make_dataset(n_episodes=6)
    victim = next(root.rglob("episode_000002.parquet"))
    table = pq.read_table(victim)
    pq.write_table(pa.concat_tables([table.slice(0, 10), table.slice(15)]), victim)  # frames 10-14 lost
    stats_path = root / "meta" / "stats.json"
    stats = json.loads(stats_path.read_text())
    stats["action"]["max"][0] += 10.0  # as if computed on other data
    stats_path.write_text(json.dumps(stats))
    report = json.loads(CliRunner().invoke(app, ["audit", str(root), "--json"]).stdout)
    assert any(f["check"] == "stats_json" and "action" in f["message"] for f in report["findings"])
    with calibra.open(root) as ds:
        gaps = dict(ds.sql("SELECT episode_index, frame_index_gaps FROM episode_metrics").rows())
    assert gaps[2] == 5 and all(v == 0 for k, v in gaps.items() if k != 2)
