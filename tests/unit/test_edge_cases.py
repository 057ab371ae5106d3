"""Datasets at the edges: no state at all, a one-frame episode. They audit; what cannot be defined
is NULL, never a crash."""

import json

import pyarrow.parquet as pq
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.conftest import delta_commands, plant_nan

runner = CliRunner()
STATE_METRICS = {"frozen_state_fraction", "stuck_joint_fraction", "action_obs_lag", "action_state_divergence",
                 "state_entropy_bits_per_dim", "contact_density", "command_offset"}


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


def test_action_and_state_of_different_widths(tmp_path):
    """A 3-D velocity command beside a 6-D state, through landing and the metrics pass: the lag,
    the offset and a stuck state dimension are measured, not NULL."""
    import numpy as np

    import calibra
    from calibra.synth.arm import Episode
    from calibra.synth.lerobot_writer import LeRobotV21Writer

    writer = LeRobotV21Writer(tmp_path / "delta", 50.0, 3, state_dim=6)
    for i in range(4):
        a, s = delta_commands(seed=i)
        if i == 3:
            s[180:, 0] = s[180, 0]  # the hand's x stops answering 60% into the episode
        writer.add(Episode(i, "reach", np.arange(len(a)) / 50.0, a.astype(np.float32), s.astype(np.float32)))
    writer.close()
    with calibra.open(str(tmp_path / "delta")) as ds:
        rows = ds.sql("SELECT action_obs_lag, command_offset, stuck_joint_fraction FROM episode_metrics "
                      "ORDER BY episode_index").rows()
    assert [r[0] for r in rows] == [1, 1, 1, 1]
    assert all(r[1] < 0.05 for r in rows)
    assert [round(r[2], 1) for r in rows] == [0.0, 0.0, 0.0, 0.4]
