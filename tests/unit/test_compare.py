"""calibra compare: deltas against a reference, interpretations only where a claim backs them."""

import json

from typer.testing import CliRunner

from calibra.cli.main import app


def _run(args):
    result = CliRunner().invoke(app, args)
    return result, json.loads(result.stdout) if result.stdout.strip().startswith("{") else None


def test_a_spiky_dataset_against_a_clean_reference(make_dataset):
    clean = make_dataset(n_episodes=16, defects={}, seed=7)
    spiky = make_dataset(n_episodes=16, defects={"jerk_spikes": 0.3}, seed=8)
    assert _run(["profile", str(clean), "--name", "clean_arm"])[0].exit_code == 0
    result, data = _run(["compare", str(spiky), "clean_arm", "--json"])
    assert result.exit_code == 0, result.output
    rows = {r["metric"]: r for r in data["metrics"]}
    jerk = rows["jerk_spike_rate"]
    assert jerk["reading"] == "worse" and jerk["delta"] > 0 and jerk["arrow"] == "▲"
    # The generated datasets are LeRobot, the class claim C002 is about: the reading is interpreted.
    assert jerk["claim"]["id"] == "C002" and jerk["interpretation"]
    for r in data["metrics"]:
        assert (r["interpretation"] is None) == (r["claim"] is None), r["metric"]
        assert r["arrow"] == ("=" if r["arrow"] == "=" else "▲" if r["delta"] > 0 else "▼")
    prune = next(a for a in data["actions"] if a["metric"] == "jerk_spike_rate")
    planted = {int(ep) for ep, e in json.loads((spiky / "calibra_defects.json").read_text()).items()
               if "jerk_spikes" in e["defects"]}
    assert prune["kind"] == "prune" and planted <= set(prune["episodes"])
    text = CliRunner().invoke(app, ["compare", str(spiky), "clean_arm"]).stdout
    assert "jerk_spike_rate" in text and "C002" in text and "[prune]" in text


def test_metrics_without_a_claim_are_not_interpreted(make_dataset):
    clean = make_dataset(n_episodes=12, defects={}, seed=9)
    assert _run(["profile", str(clean), "--name", "clean_ref"])[0].exit_code == 0
    _, data = _run(["compare", str(clean), "clean_ref", "--json"])
    unclaimed = {"pca_top2_variance", "clipping_fraction", "contact_density"}
    assert all(r["interpretation"] is None for r in data["metrics"] if r["metric"] in unclaimed)
    assert all(a["kind"] == "investigate" and "no claim" in a["text"]
               for a in data["actions"] if a["metric"] in unclaimed)


def test_unknown_reference_lists_the_known_ones(make_dataset, home):
    root = make_dataset(n_episodes=6)
    result = CliRunner().invoke(app, ["compare", str(root), "missing_ref"])
    assert result.exit_code == 3 and "known:" in result.stderr
    assert not (home / "datasets").exists()
