"""Datasets at the edges: no state at all, a one-frame episode. They audit; what cannot be defined
is NULL, never a crash."""

import json

import pyarrow.parquet as pq
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.conftest import plant_nan

runner = CliRunner()
STATE_METRICS = {"frozen_state_fraction", "stuck_joint_fraction", "action_obs_lag", "action_state_divergence",
                 "state_entropy_bits_per_dim", "contact_density"}


def _audit(root):
    result = runner.invoke(app, ["audit", str(root), "--json"])
    assert result.exit_code == 0, result.stderr
    return {m["metric"]: m for m in json.loads(result.stdout)["metrics"]}


def test_dataset_without_state(make_dataset):
    root = make_dataset(n_episodes=6)
    for f in root.rglob("*.parquet"):
        pq.write_table(pq.read_table(f).drop_columns(["observation.state"]), f)
    metrics = _audit(root)
    for name in STATE_METRICS:
        assert metrics[name]["n_episodes"] == 0 and metrics[name]["mean"] is None, name
    assert metrics["ldlj"]["n_episodes"] == 6 and metrics["jitter_cv"]["n_episodes"] == 6


def test_one_frame_episode(make_dataset):
    root = make_dataset(n_episodes=6)
    victim = next(root.rglob("episode_000002.parquet"))
    pq.write_table(pq.read_table(victim).slice(0, 1), victim)
    metrics = _audit(root)
    assert metrics["n_frames"]["n_episodes"] == 6
    assert metrics["ldlj"]["n_episodes"] == 5 and metrics["jitter_cv"]["n_episodes"] == 5


def test_nan_values_are_a_critical_flag_whatever_the_dataset_size(make_dataset):
    root = make_dataset(n_episodes=3)  # too few episodes for outliers: the rule is absolute
    plant_nan(root, episode=1, frame=4, dim=2)
    report = json.loads(runner.invoke(app, ["audit", str(root), "--json"]).stdout)
    critical = [f for f in report["findings"] if f["severity"] == "critical"]
    assert [(f["check"], f["episode_index"]) for f in critical] == [("nan_count", 1)]
