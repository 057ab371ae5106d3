"""`calibra corrupt` on generated data: the corrupted copy keeps the layout and its meta/ agrees
with its data, each planted defect moves the metric meant for it, and bad requests exit 3.
The same on the real datasets is tests/integration/test_sensitivity.py."""

import json

from typer.testing import CliRunner

from calibra.cli.main import app

runner = CliRunner()


def test_every_planted_defect_moves_its_metric(make_dataset, tmp_path):
    root = make_dataset(n_episodes=16, defects={})
    out = tmp_path / "corrupted"
    result = runner.invoke(app, ["corrupt", str(root), "--drop-frames", "0.1", "--inject-spikes", "0.05",
                                 "--add-jitter-ms", "2", "--freeze-joint", "3", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.stdout + result.stderr
    report = json.loads(result.stdout)
    assert report["all_reacted"]
    assert all(any(v == "reacted" for v in checks.values()) for checks in report["intended"].values())
    audit = json.loads(runner.invoke(app, ["audit", str(out), "--json"]).stdout)
    assert not [f for f in audit["findings"] if f["check"] in ("episode_length", "metadata")], \
        "the corrupted copy's meta/ disagrees with its data"
    assert (out / "calibra_corruption.json").exists()


def test_corrupt_without_a_defect_is_bad_input(make_dataset):
    result = runner.invoke(app, ["corrupt", str(make_dataset(n_episodes=3))])
    assert result.exit_code == 3 and "no corruption asked for" in result.stderr


def test_existing_out_folder_is_refused(make_dataset, tmp_path):
    (tmp_path / "taken").mkdir()
    result = runner.invoke(app, ["corrupt", str(make_dataset(n_episodes=3)), "--drop-frames", "0.1",
                                 "--out", str(tmp_path / "taken")])
    assert result.exit_code == 3 and "already exists" in result.stderr
