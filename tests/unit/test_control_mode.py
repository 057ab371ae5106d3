"""The control mode read from the frames: the default of every report that picks curves or
thresholds by it, where neither --control-mode nor a reference says."""

import json

import numpy as np
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.engine import control_mode
from calibra.engine import workspace as ws
from calibra.reports import score as score_report
from calibra.synth import simulate_dataset, write_lerobot_v21


def _velocity_commanded(root, n_episodes=10, seed=1, gain=0.02):
    """The generated arm's commands read as velocities: each frame's state is the last one moved by
    the command (the state of a robot driven by velocity or end-effector-delta actions)."""
    episodes = simulate_dataset(n_episodes, 120, 6, 50.0, seed, defects={})
    for ep in episodes:
        moved = np.cumsum(gain * ep.action.astype(np.float64), axis=0)
        ep.state = np.vstack([np.zeros((1, ep.action.shape[1])), moved[:-1]]).astype(np.float32)
    return write_lerobot_v21(episodes, root)


def test_a_position_servo_reads_position_and_a_velocity_command_reads_velocity(make_dataset, tmp_path):
    with calibra.open(make_dataset(n_episodes=10)) as ds:
        position = ds.info["control_mode_read"]
        guessed = ds.score()
    assert position == {"mode": "position", "episodes": 10, "velocity_episodes": 0}
    assert guessed["control_mode"] == "position" and "read from the data: position" in guessed["notes"][0]
    with calibra.open(_velocity_commanded(tmp_path / "velocity")) as ds:
        read = ds.info["control_mode_read"]
        values = ds.sql("SELECT vel_disc_rate FROM episode_metrics")["vel_disc_rate"].to_numpy()
        scored, told = ds.score(), ds.score(control_mode="position")
        certified = ds.certify()
    assert read["mode"] == "velocity" and read["velocity_episodes"] > read["episodes"] / 2
    assert scored["control_mode"] == certified["control_mode"] == "velocity"
    assert "read from the data: velocity" in scored["notes"][0]
    assert told["control_mode"] == "position" and told["notes"] == []  # --control-mode wins
    curve = next(c for c in score_report.curves("velocity") if c["metric"] == "vel_disc_rate")
    expected = np.clip((curve["bad"] - values) / (curve["bad"] - curve["good"]), 0, 1).mean()
    points = {m["metric"]: m["points"] for d in scored["dimensions"].values() for m in d["metrics"]}
    assert abs(points["vel_disc_rate"] - expected) < 1e-9


def test_a_profile_keeps_the_reading_beside_the_mode_it_was_told(tmp_path, home):
    # The reading is the dataset's evidence; only a mode someone states is what datasets compared
    # with the reference are scored by (a read mode there would override their own reading).
    root = _velocity_commanded(tmp_path / "velocity")
    told = CliRunner().invoke(app, ["profile", str(root), "--name", "told", "--control-mode", "velocity", "--json"])
    guessed = CliRunner().invoke(app, ["profile", str(root), "--name", "guessed"])
    assert told.exit_code == 0 and guessed.exit_code == 0, guessed.output
    told, saved = json.loads(told.stdout), json.loads((home / "references" / "guessed.json").read_text())
    assert told["control_mode"] == "velocity" and told["control_mode_read"]["mode"] == "velocity"
    assert saved["control_mode"] == "unknown" and saved["control_mode_read"] == told["control_mode_read"]
    assert "the frames read velocity" in guessed.stdout and "--control-mode velocity" in guessed.stdout


def test_a_state_that_never_moves_says_nothing(tmp_path):
    episodes = simulate_dataset(6, 80, 4, 50.0, 0, defects={})
    for ep in episodes:
        ep.state = np.zeros_like(ep.state)
    with calibra.open(write_lerobot_v21(episodes, tmp_path / "still")) as ds:
        assert ds.info["control_mode_read"] is None
        assert "control mode unknown" in ds.score()["notes"][0]


def test_the_sample_spans_the_dataset():
    assert control_mode.sample(list(range(5))) == [0, 1, 2, 3, 4]
    chosen = control_mode.sample(list(range(1000, 0, -1)))
    assert len(chosen) == control_mode.SAMPLE and chosen[0] == 1 and chosen[-1] == 1000
    assert chosen == sorted(set(chosen))


def test_a_catalog_built_before_the_reading_is_rebuilt_with_it(make_dataset):
    root = make_dataset(n_episodes=6)
    with calibra.open(root) as ds:
        path = ds._cat.folder / ws.DATASET_JSON
    info = json.loads(path.read_text())
    # As a build of the code before the reading left it: no reading, and another catalog signature
    # (the signature covers control_mode.py and the modules it uses).
    del info["control_mode_read"]
    info["catalog_signature"] = "built-before"
    path.write_text(json.dumps(info))
    with calibra.open(root) as ds:
        assert ds.info["control_mode_read"]["mode"] == "position"
        assert ds._cat.materialisation.computed_episodes == 0  # the metrics were reused


def test_prune_reads_quality_by_the_mode_it_is_given(tmp_path):
    root = _velocity_commanded(tmp_path / "velocity", n_episodes=8)
    runner = CliRunner()
    bad = runner.invoke(app, ["prune", str(root), "--control-mode", "torque"])
    assert bad.exit_code == 3 and len(bad.output.strip().splitlines()) == 1, bad.output
    with calibra.open(root) as ds:
        from calibra.coreset.quality import episode_quality

        read, position = episode_quality(ds._cat), episode_quality(ds._cat, "position")
        velocity = episode_quality(ds._cat, "velocity")
    assert read == velocity and read != position
    result = runner.invoke(app, ["prune", str(root), "--keep", "0.5", "--control-mode", "position", "--json"])
    assert result.exit_code == 0, result.output
    assert len(json.loads(result.output)["keep_episode_ids"]) == 4


def test_an_edit_to_the_reading_code_rebuilds_the_catalog(monkeypatch):
    # The reading is stored with the catalog: the catalog's signature covers the code that makes
    # it (control_mode.py and the calibra modules it uses), as a column's key covers its metric.
    from calibra.engine import catalog, macros

    registry = macros.scan()
    before = catalog.signature(registry)
    original = macros._Sources.text

    def edited(self, path):
        text = original(self, path)
        return text + "\n# edited\n" if path.name == "control_mode.py" else text

    monkeypatch.setattr(macros._Sources, "text", edited)
    assert catalog.signature(registry) != before
