"""experiments/ stays runnable: every script answers --help, and the ablation table is computed right."""

import subprocess
import sys

import pytest

from tests.conftest import EXPERIMENTS, experiment


@pytest.mark.parametrize("script", sorted(str(p.relative_to(EXPERIMENTS)) for p in EXPERIMENTS.rglob("*.py")
                                          if not p.name.startswith("_")))
def test_every_experiment_answers_help(script):
    p = subprocess.run([sys.executable, str(EXPERIMENTS / script), "--help"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and "usage:" in p.stdout, p.stderr


def _aggregate():
    return experiment("aggregate_ablation")


def test_the_ablation_table_counts_wins_ties_and_losses():
    report = {"datasets": {"d": {"runs": {
        "full": {"1.0": [0.1] * 5},
        "random": {"0.3": [1.0, 1.1, 0.9, 1.0, 1.05]},
        "good": {"0.3": [0.5, 0.55, 0.45, 0.5, 0.52]},  # clearly better on every seed
        "bad": {"0.3": [2.0, 2.1, 1.9, 2.05, 2.0]},
        "same": {"0.3": [1.0, 1.2, 0.8, 1.05, 1.0]},
    }}}}
    summary = _aggregate().aggregate(report)["summary"]
    assert (summary["good"]["win"], summary["bad"]["loss"], summary["same"]["tie"]) == (1, 1, 1)
    assert summary["good"]["mean_rank"] == 1.0 and summary["bad"]["mean_rank"] == 4.0
    assert summary["good"]["mean_improvement_over_random"] == pytest.approx((4 * 0.5 + 0.53 / 1.05) / 5)
    good = summary["good"]
    assert list(summary)[0] == "good"
    assert good["median_improvement_over_random"] == pytest.approx(good["mean_improvement_over_random"])
