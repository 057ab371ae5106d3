"""calibra certify: verdicts, exit codes, thresholds as data, strict mode, remediation."""

import json

import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.reports import certify as certify_report
from tests.conftest import plant_nan


def _certify(args):
    result = CliRunner().invoke(app, ["certify", *args, "--json"])
    return result, json.loads(result.stdout) if result.stdout.strip().startswith("{") else None


def test_nan_values_fail_certification_with_a_numbered_remedy(make_dataset):
    root = make_dataset(n_episodes=8, defects={})
    plant_nan(root, episode=2, frame=3, dim=1)
    result, data = _certify([str(root)])
    assert result.exit_code == 2 and data["verdict"] == "NOT CERTIFIED"
    nan = [f for f in data["failures"] if f["rule"] == "nan_values"]
    assert nan and nan[0]["episodes"] == [2]
    assert any(step[0].isdigit() and "NaN" in step and "(2)" in step for step in data["remediation"])
    assert {"verdict", "warnings", "failures", "remediation"} <= set(data)


def test_verdicts_follow_failures_then_warnings_and_strict_turns_warnings_into_failures(make_dataset):
    root = make_dataset(n_episodes=12, defects={"jerk_spikes": 0.25}, seed=5)
    _, data = _certify([str(root)])
    if data["failures"]:
        assert data["verdict"] == "NOT CERTIFIED"
    elif data["warnings"]:
        assert data["verdict"] == "PROVISIONALLY CERTIFIED"
    else:
        assert data["verdict"] == "CERTIFIED"
    _, strict = _certify([str(root), "--strict"])
    assert strict["warnings"] == []
    assert len(strict["failures"]) == len(data["failures"]) + len(data["warnings"])
    expected = 2 if strict["failures"] else 0
    assert CliRunner().invoke(app, ["certify", str(root), "--strict"]).exit_code == expected


def test_policy_family_applies_its_chunk(make_dataset):
    root = make_dataset(n_episodes=8, n_frames=60, defects={})  # every episode < ACT's 100-step chunk
    _, act = _certify([str(root), "--policy", "act"])
    chunk = [f for f in act["failures"] if f["rule"] == "shorter_than_chunk"]
    assert chunk and chunk[0]["value"] == 1.0
    _, diffusion = _certify([str(root), "--policy", "diffusion"])  # 16 steps: all episodes are long enough
    assert not [f for f in diffusion["failures"] + diffusion["warnings"] if f["rule"] == "shorter_than_chunk"]
    _, none = _certify([str(root)])
    assert not [r for r in none["rules"] if r["rule"] == "shorter_than_chunk"]


def test_thresholds_depend_on_control_mode_and_are_data(make_dataset):
    table = certify_report.rules()
    jerk = {r["control_mode"]: (r["warn"], r["fail"]) for r in table if r["rule"] == "jerk_spikes"}
    assert set(jerk) == {"position", "velocity"} and jerk["position"] != jerk["velocity"]
    root = make_dataset(n_episodes=8)
    with calibra.open(root) as ds:
        position = ds.certify(control_mode="position")
        velocity = ds.certify(control_mode="velocity")
    used = {m: {(r["warn"], r["fail"]) for r in res["rules"] if r["rule"] == "jerk_spikes"}
            for m, res in (("position", position), ("velocity", velocity))}
    assert used == {"position": {jerk["position"]}, "velocity": {jerk["velocity"]}}
    assert position["notes"] == [] and velocity["control_mode"] == "velocity"


def test_the_mode_read_from_the_data_is_said_and_bad_flags_exit_3(make_dataset):
    root = make_dataset(n_episodes=6)
    _, data = _certify([str(root)])
    assert data["control_mode"] == "position" and "read from the data: position" in data["notes"][0]
    for args in (["--policy", "rt1"], ["--control-mode", "torque"], ["--reference", "nope"]):
        result = CliRunner().invoke(app, ["certify", str(root), *args])
        assert result.exit_code == 3, args


@pytest.mark.parametrize("broken_file", [True])
def test_a_damaged_file_is_a_critical_failure(make_dataset, broken_file):
    root = make_dataset(n_episodes=8)
    victim = next(root.rglob("episode_000003.parquet"))
    victim.write_bytes(victim.read_bytes()[:200])
    _, data = _certify([str(root)])
    assert data["verdict"] == "NOT CERTIFIED"
    assert any(f["rule"] == "unreadable_file" for f in data["failures"])
    assert any("Re-download or re-export" in step for step in data["remediation"])
