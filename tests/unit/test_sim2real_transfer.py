"""sim2real and transfer on generated datasets: a dataset against itself has no gap at all,
--select-nearest keeps a coreset, and bad input is one line, exit 3."""

import json

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_a_dataset_against_itself_reads_low_and_direct(make_dataset):
    root = make_dataset(n_episodes=10)
    result = _invoke("sim2real", root, root, "--json")
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    assert r["risk"] == "LOW" and r["pai"] == pytest.approx(100.0)
    for role in ("action", "state"):
        for row in r["dimensions"][role]:
            assert row["w1"] == 0 and row["ks"] == 0 and row["kl_sim_real"] == pytest.approx(0, abs=1e-12)
            assert row["coverage"] == 1
    assert r["joint"]["energy"] == 0 and r["dynamics"]["cross_ratio"] == pytest.approx(1.0)
    assert all(c["score"] == pytest.approx(1.0) for c in r["components"].values() if c["score"] is not None)
    same = json.loads(_invoke("transfer", root, root, "--json").stdout)
    assert same["level"] == "DIRECT" and {d["level"] for d in same["dimensions"].values()} == {"DIRECT"}


def test_a_shifted_copy_reads_a_gap_in_its_distribution(make_dataset, tmp_path):
    root = make_dataset(n_episodes=10)
    shifted = tmp_path / "shifted"
    assert _invoke("corrupt", root, "--action-bias", "1.0", "--out", shifted).exit_code in (0, 1)
    r = json.loads(_invoke("sim2real", shifted, root, "--json").stdout)
    assert r["pai"] < 95 and r["components"]["action_distribution"]["score"] < 0.8
    assert r["components"]["smoothness"]["score"] == pytest.approx(1.0, abs=1e-6)  # a constant moves no jerk


def test_select_nearest_keeps_a_coreset(make_dataset, tmp_path):
    sim, real = make_dataset(n_episodes=8), make_dataset(n_episodes=6, seed=3)
    result = _invoke("sim2real", sim, real, "--select-nearest", 3, "--json")
    assert result.exit_code in (0, 1, 2), result.output
    chosen = json.loads(result.stdout)["selected"]
    assert len(chosen["keep_episode_ids"]) == 3 and chosen["strategy"] == "sim2real-nearest"
    rows = json.loads(_invoke("query", sim, "SELECT decision, count(*) AS n FROM coreset GROUP BY 1 ORDER BY 1",
                              "--format", "json").stdout)
    assert rows == [{"decision": "keep", "n": 3}, {"decision": "not_selected", "n": 5}]


def _rename_dimensions(root, prefix):
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    for key in ("action", "observation.state"):
        f = info["features"][key]
        f["names"] = [f"{prefix}_{i}" for i in range(f["shape"][0])]
    info_path.write_text(json.dumps(info))


@pytest.mark.parametrize("case", ["missing", "same_path_other_options", "no_shared_dimension", "bad_option",
                                  "too_many_nearest"])
def test_bad_input_is_one_line(make_dataset, tmp_path, case):
    # b is 6-D: with names on both sides that share none, nothing is comparable
    a, b = make_dataset(n_episodes=4), make_dataset(n_episodes=4, seed=2, dim=6)
    args = {"missing": [a, tmp_path / "nowhere"],
            "same_path_other_options": [a, a, "--sim-option", "fps=10"],
            "no_shared_dimension": [a, b],
            "bad_option": [a, b, "--real-option", "colour=red"],
            "too_many_nearest": [a, b, "--select-nearest", 50]}[case]
    if case == "no_shared_dimension":
        _rename_dimensions(a, "left")
        _rename_dimensions(b, "right")
    result = _invoke("sim2real", *args)
    assert result.exit_code == 3, result.output
    assert "\n" not in result.stderr.strip() and "Traceback" not in result.output
