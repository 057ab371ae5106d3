"""calibra score, profile and references on generated datasets."""

import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.exit_codes import ExitCode
from calibra.reports import score as score_report
from tests.conftest import SHARED_DATA

HEAVY = {"jerk_spikes": 0.5, "dropped_frames": 0.5, "timestamp_jitter": 0.4}


def _json(args):
    result = CliRunner().invoke(app, args)
    return result, (json.loads(result.stdout) if result.stdout.strip().startswith(("{", "[")) else None)


def test_defects_lower_the_dimensions_they_belong_to(make_dataset):
    clean = make_dataset(n_episodes=16, defects={}, seed=1)
    broken = make_dataset(n_episodes=16, defects=HEAVY, seed=1)
    with calibra.open(clean) as ds:
        a = ds.score()
    with calibra.open(broken) as ds:
        b = ds.score()
    assert a["score"] > b["score"]
    assert a["dimensions"]["temporal"]["points"] > b["dimensions"]["temporal"]["points"]
    assert a["dimensions"]["smoothness"]["points"] > b["dimensions"]["smoothness"]["points"]
    assert set(a["dimensions"]) == {"temporal", "smoothness", "coverage", "task_structure"}
    assert [d["max_points"] for d in a["dimensions"].values()] == [25, 35, 25, 15]


def test_points_follow_the_curve_table(make_dataset):
    root = make_dataset(n_episodes=10, defects=HEAVY, seed=2)
    curve = next(c for c in score_report.curves() if c["metric"] == "jerk_spike_rate")
    with calibra.open(root) as ds:
        values = ds.sql("SELECT jerk_spike_rate FROM episode_metrics")["jerk_spike_rate"].to_numpy()
        result = ds.score()
    expected = np.clip((curve["bad"] - values) / (curve["bad"] - curve["good"]), 0, 1).mean()
    got = next(m for m in result["dimensions"]["smoothness"]["metrics"] if m["metric"] == "jerk_spike_rate")
    assert got["points"] == pytest.approx(expected)
    dim = result["dimensions"]["smoothness"]
    measured = [m for m in dim["metrics"] if m["n_episodes"]]
    weighted = sum(m["weight"] * m["points"] for m in measured) / sum(m["weight"] for m in measured)
    assert dim["points"] == pytest.approx(35 * weighted)
    total = sum(d["points"] for d in result["dimensions"].values() if d["points"] is not None)
    possible = sum(d["max_points"] for d in result["dimensions"].values() if d["points"] is not None)
    assert result["score"] == pytest.approx(100 * total / possible, abs=0.05)


def test_velocity_commands_are_scored_by_the_velocity_curves(make_dataset):
    root = make_dataset(n_episodes=10, defects=HEAVY, seed=2)
    with calibra.open(root) as ds:
        values = ds.sql("SELECT vel_disc_rate FROM episode_metrics")["vel_disc_rate"].to_numpy()
        guessed, velocity = ds.score(), ds.score(control_mode="velocity")
    assert guessed["control_mode"] == "position" and "read from the data: position" in guessed["notes"][0]
    assert velocity["control_mode"] == "velocity" and velocity["notes"] == []

    def metrics(result):
        return {m["metric"]: m for d in result["dimensions"].values() for m in d["metrics"]}

    for result, mode in ((guessed, "position"), (velocity, "velocity")):
        curve = next(c for c in score_report.curves(mode) if c["metric"] == "vel_disc_rate")
        expected = np.clip((curve["bad"] - values) / (curve["bad"] - curve["good"]), 0, 1).mean()
        assert metrics(result)["vel_disc_rate"]["points"] == pytest.approx(expected)
    assert metrics(velocity)["vel_disc_rate"]["points"] > metrics(guessed)["vel_disc_rate"]["points"]
    assert metrics(velocity)["ldlj"] == metrics(guessed)["ldlj"]  # one curve for any mode
    assert [c["metric"] for c in score_report.curves("velocity")] == [c["metric"] for c in score_report.curves()]
    result = CliRunner().invoke(app, ["score", str(root), "--control-mode", "torque"])
    assert result.exit_code == 3 and len(result.output.strip().splitlines()) == 1, result.output


@pytest.mark.parametrize("value,code,category", [
    (100, ExitCode.OK, "Excellent"), (90, ExitCode.OK, "Excellent"), (75, ExitCode.OK, "Good"),
    (74.9, ExitCode.WARN, "Fair"), (60, ExitCode.WARN, "Fair"), (40, ExitCode.WARN, "Poor"),
    (39.9, ExitCode.FAIL, "Critical"), (0, ExitCode.FAIL, "Critical"),
])
def test_categories_and_exit_codes(value, code, category):
    assert score_report.exit_code(value) == code
    assert score_report.category(value)[0] == category


def test_cli_json_exit_code_and_badge(make_dataset):
    root = make_dataset(n_episodes=10, seed=3)
    result, data = _json(["score", str(root), "--json"])
    assert {"score", "category", "dimensions"} <= set(data)
    assert all("points" in d for d in data["dimensions"].values())
    assert result.exit_code == score_report.exit_code(data["score"])
    badge = CliRunner().invoke(app, ["score", str(root), "--badge"]).stdout.strip()
    assert re.fullmatch(r"!\[calibra score\]\(https://img\.shields\.io/badge/calibra%20score-\d+%2F100%20"
                        r"(Excellent|Good|Fair|Poor|Critical)-(brightgreen|green|yellow|orange|red)\)", badge), badge


def test_unknown_reference_lists_the_known_ones_before_landing(make_dataset, home):
    root = make_dataset(n_episodes=6)
    result = CliRunner().invoke(app, ["score", str(root), "--reference", "no_such_reference"])
    assert result.exit_code == 3
    assert "no_such_reference" in result.stderr and "known:" in result.stderr
    assert not (home / "datasets").exists()


def test_profile_is_listed_and_moves_the_curves(make_dataset, home):
    clean = make_dataset(n_episodes=16, defects={}, seed=4)
    broken = make_dataset(n_episodes=16, defects=HEAVY, seed=4)
    for root, name in ((clean, "clean_ref"), (broken, "broken_ref")):
        result, data = _json(["profile", str(root), "--name", name, "--control-mode", "position", "--json"])
        assert result.exit_code == 0, result.output
        assert (home / "references" / f"{name}.json").exists()
        assert {"mean", "ci_low", "ci_high", "p10", "p50", "p90"} <= set(data["metrics"]["jitter_cv"])
        assert data["fps"] == 50.0 and data["n_episodes"] == 16 and data["control_mode"] == "position"
    _, listed = _json(["references", "--json"])
    names = {r["name"] for r in listed}
    assert {"clean_ref", "broken_ref"} <= names
    if SHARED_DATA.is_dir():
        assert "lerobot_v30_so101_record_test" in names  # the shipped profiles are listed beside the user's
    _, against_clean = _json(["score", str(clean), "--reference", "clean_ref", "--json"])
    _, against_broken = _json(["score", str(clean), "--reference", "broken_ref", "--json"])
    # A worse reference moves every lower-is-better curve towards worse values: the same data scores higher.
    assert against_broken["score"] >= against_clean["score"]
    assert against_clean["reference"] == "clean_ref"


def test_profile_rejects_bad_names_and_modes(make_dataset):
    root = make_dataset(n_episodes=6)
    bad_name = CliRunner().invoke(app, ["profile", str(root), "--name", "../evil"])
    assert bad_name.exit_code == 3 and "not a usable reference name" in bad_name.stderr
    bad_mode = CliRunner().invoke(app, ["profile", str(root), "--name", "ok", "--control-mode", "torque"])
    assert bad_mode.exit_code == 3 and "--control-mode" in bad_mode.stderr


def test_scoring_doc_is_generated_from_the_tables():
    from calibra.resources import data_dir

    doc = data_dir("sql").parent / "docs" / "scoring.md"
    assert doc.read_text() == score_report.markdown(), "run: python -m calibra.reports.score > docs/scoring.md"
