"""calibra predict, --record-outcome, outcomes and calibrate on generated datasets."""

import json

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.engine import workspace as ws
from calibra.project import outcomes as outcome_store


def _invoke(*args, **kw):
    return CliRunner().invoke(app, [str(a) for a in args], **kw)


@pytest.fixture
def clean(make_dataset):
    return make_dataset(n_episodes=12, defects={}, seed=31, name="clean")


def test_predict_json_holds_the_promised_keys_and_worse_data_predicts_lower(clean, make_dataset, home):
    result = _invoke("predict", clean, "--policy", "act", "--json")
    assert result.exit_code in (0, 1, 2), result.output
    good = json.loads(result.output)
    assert {"predicted", "interval", "level", "penalties", "outcomes_used"} <= set(good)
    assert good["interval"][0] <= good["predicted"] <= good["interval"][1]
    assert good["outcomes_used"]["n"] == 0 and good["predictor_version"] == "heuristic-1"
    broken = make_dataset(n_episodes=12, defects={"dropped_frames": 0.6, "jerk_spikes": 0.6}, seed=31, name="bad")
    bad = json.loads(_invoke("predict", broken, "--policy", "act", "--json").output)
    assert bad["predicted"] < good["predicted"]
    assert {p["feature"] for p in bad["penalties"][:4]} & {"dropout_rate", "jerk_spike_rate"}
    assert all(p["why"] for p in bad["penalties"])


def test_single_step_bc_is_not_penalised_for_a_clock_it_never_reads(make_dataset, home):
    # Dropped frames and an uneven clock: a chunked policy plays actions at the recorded rate and
    # pays for both; single-step behaviour cloning learns each observation-action pair on its own.
    shaky = make_dataset(n_episodes=12, defects={"dropped_frames": 0.6, "timestamp_jitter": 0.6}, seed=31)
    act, bc = (json.loads(_invoke("predict", shaky, "--policy", p, "--json").output) for p in ("act", "bc"))
    chunked, single = ({p["feature"]: p["points"] for p in r["penalties"]} for r in (act, bc))
    assert chunked["dropout_rate"] > 5 and chunked["jitter_cv"] > 1, act["penalties"]
    assert single.get("dropout_rate", 0) < chunked["dropout_rate"] / 4 and "jitter_cv" not in single, single
    assert bc["predicted"] > act["predicted"] and bc["policy"] == "bc"


def test_a_rate_outside_0_1_and_an_unknown_policy_are_exit_3(clean):
    for args in (("--record-outcome", "1.5"), ("--record-outcome", "-0.1"), ("--policy", "rnn")):
        result = _invoke("predict", clean, *args)
        assert result.exit_code == 3 and "Traceback" not in result.output, result.output
        assert len(result.output.strip().splitlines()) == 1


def test_recording_twice_keeps_both_and_later_predictions_lean_on_them(clean, home, tmp_path):
    first = json.loads(_invoke("predict", clean, "--json").output)
    for rate in (0.2, 0.25):
        result = _invoke("predict", clean, "--record-outcome", rate, "--note", "sim eval", "--json")
        assert result.exit_code == 0, result.output
    listed = json.loads(_invoke("outcomes", "--json").output)
    assert [r["measured"] for r in listed] == [0.2, 0.25] and all(r["note"] == "sim eval" for r in listed)
    assert listed[0]["features"] and listed[0]["fingerprint"]
    after = json.loads(_invoke("predict", clean, "--json").output)
    assert after["outcomes_used"]["n"] == 2 and after["outcomes_used"]["nearest"][0]["distance"] == 0
    assert abs(after["predicted"] - 0.225) < abs(first["predicted"] - 0.225)
    out = tmp_path / "outcomes.jsonl"
    assert _invoke("outcomes", "--export", out).exit_code == 0
    assert [json.loads(x)["measured"] for x in out.read_text().splitlines()] == [0.2, 0.25]
    with calibra.open(clean) as ds:  # the outcomes view in the dataset's catalog
        assert ds.sql("SELECT count(*) AS n FROM outcomes")["n"][0] == 2


def test_outcomes_are_blended_only_into_predictions_scored_by_their_control_mode(clean, home):
    result = _invoke("predict", clean, "--control-mode", "velocity", "--record-outcome", 0.4, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["control_mode"] == "velocity"
    assert json.loads(_invoke("outcomes", "--json").output)[0]["control_mode"] == "velocity"
    assert "velocity" in _invoke("outcomes").output
    position = json.loads(_invoke("predict", clean, "--json").output)
    velocity = json.loads(_invoke("predict", clean, "--control-mode", "velocity", "--json").output)
    assert position["control_mode"] == "position" and position["notes"]
    assert position["outcomes_used"]["n"] == 0 and velocity["outcomes_used"]["n"] == 1
    bad = _invoke("predict", clean, "--control-mode", "torque")
    assert bad.exit_code == 3 and len(bad.output.strip().splitlines()) == 1, bad.output


def test_an_outcome_interrupted_mid_write_leaves_no_record(clean, home, monkeypatch):
    assert _invoke("predict", clean, "--record-outcome", 0.5).exit_code == 0

    def crash(table, where, **_):
        with open(where, "wb") as fh:
            fh.write(b"PAR1 half a file")
        raise OSError(28, "No space left on device")  # the disk filled up half way through

    with calibra.open(clean) as ds:
        ds.predict()  # everything but the write, done before the crash
        monkeypatch.setattr(pq, "write_table", crash)
        with pytest.raises(OSError):
            ds.record_outcome(0.9, None, "never finished")
        monkeypatch.undo()
    folder = home / ws.OUTCOMES_DIR
    assert [p.suffix for p in folder.iterdir()] == [".parquet"]  # the temporary file went with the crash
    assert [r["measured"] for r in outcome_store.load(home)] == [0.5]


def test_calibrate_needs_ten_outcomes_then_fits_and_predict_uses_it(make_dataset, home):
    roots = [make_dataset(n_episodes=8, defects={"jerk_spikes": f, "dropped_frames": f}, seed=40 + i, name=f"d{i}")
             for i, f in enumerate((0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9))]
    for i, root in enumerate(roots[:9]):
        assert _invoke("predict", root, "--policy", "act", "--record-outcome", round(0.9 - 0.08 * i, 2)).exit_code == 0
    short = _invoke("calibrate", "--policy", "act")
    assert short.exit_code == 3 and "holds 9 outcome(s) for policy act" in short.output and "1 more" in short.output
    assert _invoke("predict", roots[9], "--policy", "act", "--record-outcome", 0.18).exit_code == 0
    fitted = _invoke("calibrate", "--policy", "act", "--json")
    assert fitted.exit_code == 0, fitted.output
    report = json.loads(fitted.output)
    assert report["version"] == "fitted-act-v1" and report["n_outcomes"] == 10
    assert {"mae", "spearman"} <= set(report["before"]) and {"mae", "spearman"} <= set(report["after_leave_one_out"])
    assert (home / ws.PREDICTOR_DIR / "act-v1.json").is_file()
    again = json.loads(_invoke("predict", roots[0], "--policy", "act", "--json").output)
    assert again["predictor_version"] == "fitted-act-v1"
    assert json.loads(_invoke("calibrate", "--policy", "act", "--json").output)["version"] == "fitted-act-v2"


def test_a_fitted_weight_speaks_only_for_the_badness_its_outcomes_saw(home):
    # Ten outcomes in which stuck_joint_fraction never passed 0.2 but went with lower success (a
    # confound): the fit gives it a large weight. At a badness of 1, beyond what the fit saw, the
    # heuristic's own weight applies to the excess and the prediction does not sink to nothing.
    from calibra.reports.calibrate import calibrate
    from calibra.reports.predict import estimate, heuristic, model

    for i in range(10):
        b = 0.02 * i
        outcome_store.record(home, {"dataset": f"d{i}", "source": f"d{i}", "fingerprint": None, "policy": "bc",
                                    "measured": 0.9 - 4 * b, "predicted": 0.9, "predictor_version": "heuristic-1",
                                    "features": {"stuck_joint_fraction": b}, "note": None})
    calibrate(home, "bc")
    m = model(home, "bc")
    assert m["weights"]["stuck_joint_fraction"] > 0.9 and m["seen"]["stuck_joint_fraction"] == pytest.approx(0.18)
    stuck = {"stuck_joint_fraction": 1.0}
    prior = m["prior"]["stuck_joint_fraction"]
    expected = m["ceiling"] * (1 - m["weights"]["stuck_joint_fraction"] * 0.18 - prior * 0.82)
    assert heuristic(stuck, m) == pytest.approx(expected)
    assert heuristic(stuck, m) > m["ceiling"] * (1 - m["weights"]["stuck_joint_fraction"])
    # Inside the range the fit saw, its weight alone.
    inside = {"stuck_joint_fraction": 0.1}
    assert heuristic(inside, m) == pytest.approx(m["ceiling"] * (1 - m["weights"]["stuck_joint_fraction"] * 0.1))
    assert estimate(stuck, home, "bc")["heuristic"] == pytest.approx(expected)


def test_the_card_shows_the_prediction(clean):
    result = _invoke("card", clean, "--policy", "act")
    assert result.exit_code == 0 and "**Predicted success** (act)" in result.output
