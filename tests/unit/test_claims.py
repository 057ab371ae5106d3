"""The claim registry: confidence from evidence, --check and --update, the generated page."""

import copy
import json

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.reports import claims as registry
from calibra.reports import references


def _claim(**overrides) -> dict:
    claim = {
        "id": "T001", "status": "active", "assertion": "jitter stays low", "metric": "jitter_cv",
        "statistic": "p90", "dataset_class": {"format": ["lerobot"]}, "condition": {"op": "<=", "value": 0.01},
        "falsification": "a profile above 0.01", "interpretation": {"worse": "clock varies"},
        "evidence": [], "pending_tests": [],
    }
    claim.update(overrides)
    return claim


def _profile(value: float, fmt: str = "lerobot") -> dict:
    return {"format": fmt, "metrics": {"jitter_cv": {"p90": value}}, "dataset_level": {}}


@pytest.mark.parametrize("supporting,label", [(0, "NOT VALIDATED"), (1, "LOW"), (2, "MEDIUM"), (3, "HIGH"),
                                              (4, "HIGH"), (5, "STRONG"), (9, "STRONG")])
def test_confidence_is_derived_from_the_supporting_evidence(supporting, label):
    evidence = [{"reference": f"r{i}", "value": 0.0, "supports": True} for i in range(supporting)]
    evidence.append({"reference": "against", "value": 1.0, "supports": False})
    assert registry.confidence(_claim(evidence=evidence)) == label


def test_evidence_comes_from_the_profiles_of_the_class_and_contradictions_are_named():
    profiles = {"a": _profile(0.0), "b": _profile(0.5), "c": _profile(0.0, fmt="hdf5")}
    claim = _claim()
    claim["evidence"] = registry.evidence_from(claim, profiles)
    assert [(e["reference"], e["supports"]) for e in claim["evidence"]] == [("a", True), ("b", False)]
    s = registry.summary(claim)
    assert s["confidence"] == "LOW" and s["contradicted_by"] == ["b (0.5)"]


def test_check_finds_every_unsound_registry():
    profiles = {"a": _profile(0.0)}
    sound = _claim()
    sound["evidence"] = registry.evidence_from(sound, profiles)
    assert registry.check([sound], profiles) == []
    too_many = [sound, {**copy.deepcopy(sound), "id": "T002"}]
    assert any("2 active claims but only 1 reference" in p for p in registry.check(too_many, profiles))
    ghost = copy.deepcopy(sound)
    ghost["evidence"].append({"reference": "nowhere", "value": 0.0, "supports": True})
    assert any("cites reference 'nowhere'" in p for p in registry.check([ghost], profiles))
    tampered = copy.deepcopy(sound)
    tampered["evidence"][0]["value"] = 0.004
    assert any("evidence is not what the reference profiles give" in p for p in registry.check([tampered], profiles))
    retired = [sound, {**copy.deepcopy(sound), "id": "T002", "status": "retired"}]
    assert registry.check(retired, profiles) == []


def test_check_fails_on_a_profile_made_with_another_definition(tmp_path):
    import shutil

    from calibra.engine import macros
    from calibra.resources import data_dir

    registry_now = macros.scan()
    profiles = {"a": {**_profile(0.0), "macro_keys": {"jitter_cv": registry_now["jitter_cv"].key}}}
    sound = _claim()
    sound["evidence"] = registry.evidence_from(sound, profiles)
    assert registry.check([sound], profiles, registry_now) == []
    edited = tmp_path / "macros"
    shutil.copytree(data_dir("macros"), edited)
    path = edited / "temporal" / "jitter_cv.sql"
    path.write_text(path.read_text().replace("stddev_samp(dt)", "stddev_pop(dt)"))  # same version, other code
    problems = registry.check([sound], profiles, macros.scan(edited))
    assert any("reference a was made with other definitions of jitter_cv" in p for p in problems), problems


def test_the_shipped_profiles_were_made_by_the_shipped_definitions():
    from calibra.engine import macros

    for name, profile in references.shipped().items():
        assert registry.stale_definitions(profile, macros.scan()) == [], \
            f"{name}: re-run python experiments/make_references.py"


def test_update_rewrites_the_evidence(tmp_path):
    path = tmp_path / "T001.json"
    path.write_text(json.dumps(_claim()))
    found = registry.load_all(tmp_path)
    assert registry.update(found, {"a": _profile(0.002)}) == ["T001"]
    assert json.loads(path.read_text())["evidence"] == [{"reference": "a", "value": 0.002, "supports": True}]


def test_a_malformed_claim_is_bad_input(tmp_path):
    (tmp_path / "X.json").write_text(json.dumps({"id": "X"}))
    with pytest.raises(Exception, match="is not a claim"):
        registry.load_all(tmp_path)


def test_the_shipped_registry_is_sound_and_documented():
    result = CliRunner().invoke(app, ["claims", "--check", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["problems"] == [] and data["n_references"] == len(references.shipped())
    assert len([c for c in data["claims"] if c["status"] == "active"]) <= data["n_references"]
    doc = registry.folder().parent / "docs" / "claims.md"
    assert doc.read_text() == registry.markdown(registry.load_all()), \
        "run: python -m calibra.reports.claims > docs/claims.md"


def test_the_catalog_views_show_the_registry_with_the_same_confidence(make_dataset):
    import calibra

    with calibra.open(make_dataset(n_episodes=4)) as ds:
        rows = {r["id"]: r for r in ds.sql("SELECT id, confidence, supporting FROM claims").to_dicts()}
        names = set(ds.sql("SELECT name FROM reference_profiles")["name"].to_list())
        metrics = ds.sql("SELECT count(*) AS n FROM reference_metrics WHERE metric = 'jitter_cv'")["n"][0]
    found = registry.load_all()
    assert {c["id"]: registry.confidence(c) for c in found} == {i: r["confidence"] for i, r in rows.items()}
    assert names == set(references.shipped()) and metrics == len(names)
