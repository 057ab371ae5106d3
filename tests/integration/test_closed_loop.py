"""experiments/closed_loop/sweep.py --quick: Metaworld demonstrations recorded as LeRobot, three
conditions landed and predicted by calibra, a behaviour-cloning policy trained on each and
measured in closed loop, the report written: the harness works end to end."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration
pytest.importorskip("metaworld", reason="the closed-loop extra is not installed (pip install "
                                        "'calibra-robotics[closed-loop]'; the dev extra has it)")
pytest.importorskip("sklearn", reason="the closed-loop extra is not installed")
SWEEP = Path(__file__).resolve().parents[2] / "experiments" / "closed_loop" / "sweep.py"


def test_the_quick_sweep_runs_end_to_end(tmp_path):
    out = tmp_path / "closed_loop.json"
    done = subprocess.run([sys.executable, str(SWEEP), "--quick", "--out", str(out)], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(out.read_text())
    rows = {r["defect"]: r for r in report["conditions"]}
    assert set(rows) == {"clean", "action_bias", "failed_demos"} and report["tasks"] == ["reach-v3"]
    for r in rows.values():
        assert 0 <= r["interval"][0] <= r["predicted"] <= r["interval"][1] <= 1
        assert 0 <= r["measured"] <= 1 and len(r["measured_by_seed"]) == 1
    # The source marks the failed attempts: predict sees them, whatever the smoothness metrics say
    assert rows["failed_demos"]["predicted"] < rows["clean"]["predicted"]
    assert "failed_demo_fraction" in rows["failed_demos"]["top_penalties"]
    assert report["summary"]["n_conditions"] == 3 and "calibrate needs 10" in report["calibration_skipped"]
    assert (tmp_path / "closed_loop.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The same run again, its rates taken from the first: the same recordings give the same
    # predictions, with no training; a run of another seed is refused.
    again = tmp_path / "again.json"
    done = subprocess.run([sys.executable, str(SWEEP), "--quick", "--measured-from", str(out), "--out", str(again)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    repeated = {r["defect"]: r for r in json.loads(again.read_text())["conditions"]}
    for kind, r in rows.items():
        assert repeated[kind]["measured_by_seed"] == r["measured_by_seed"]
        assert repeated[kind]["predicted"] == r["predicted"]
    other = subprocess.run([sys.executable, str(SWEEP), "--quick", "--seed", "1", "--measured-from", str(out)],
                           capture_output=True, text=True, timeout=600)
    assert other.returncode != 0 and "made with other seed" in other.stderr
    assert report["packages"]["metaworld"] and report["packages"]["scikit-learn"]
    report["packages"]["numpy"] = "0.0"  # rates measured under another numpy are not this run's either
    older = tmp_path / "older.json"
    older.write_text(json.dumps(report))
    refused = subprocess.run([sys.executable, str(SWEEP), "--quick", "--measured-from", str(older)],
                             capture_output=True, text=True, timeout=600)
    assert refused.returncode != 0 and "numpy (0.0 there" in refused.stderr, refused.stderr[-2000:]
