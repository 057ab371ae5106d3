"""One unreadable file inside a readable dataset is a finding, not bad input (DESIGN.md)."""

import json

from typer.testing import CliRunner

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
