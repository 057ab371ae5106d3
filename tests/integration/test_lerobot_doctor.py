"""Calibra finds at least what lerobot-doctor finds on the same data (the demo dataset).

Runs `lerobot-doctor check --json` (PyPI: lerobot-doctor; $LEROBOT_DOCTOR or on PATH) and maps
each of its warnings to the calibra finding that covers it. A warning of a kind this test does not
know fails the test, so a new lerobot-doctor check cannot slip by unmatched.
"""

import json
import os
import re
import shutil
import subprocess

import pytest

import calibra
from calibra.synth.demo import build_demo

pytestmark = pytest.mark.integration
DOCTOR = os.environ.get("LEROBOT_DOCTOR") or shutil.which("lerobot-doctor")
TIMING_METRICS = {"dropout_rate", "jitter_cv", "implied_dropout_rate"}


def _doctor_warnings(root) -> list[str]:
    p = subprocess.run([DOCTOR, "check", str(root), "--json"], capture_output=True, text=True, timeout=900)
    report = json.loads(p.stdout)
    return [m["message"] for check in report["checks"] for m in check["messages"] if m["severity"] != "PASS"]


@pytest.mark.skipif(DOCTOR is None, reason="lerobot-doctor is not installed (pip install lerobot-doctor, or set "
                                           "LEROBOT_DOCTOR to its executable; .ci/run does)")
def test_calibra_covers_every_lerobot_doctor_warning_on_the_demo(home):
    root = build_demo()
    warnings = _doctor_warnings(root)
    assert warnings, "lerobot-doctor found nothing: the comparison would prove nothing"
    with calibra.open(root) as ds:
        flags = ds.sql("SELECT episode_index, metric, message FROM flags").to_dicts()
        images = ds.info["image_columns"]
    by_episode: dict[int, set[str]] = {}
    for f in flags:
        if f["episode_index"] is not None:
            by_episode.setdefault(f["episode_index"], set()).add(f["metric"])
    unmatched = []
    for message in warnings:
        if m := re.match(r"Episode (\d+): (\d+ dropped frame|Mean interval)", message):
            covered = bool(by_episode.get(int(m.group(1)), set()) & TIMING_METRICS)
        elif re.match(r"Total dropped frame gaps", message):
            covered = any(f["metric"] in TIMING_METRICS for f in flags)
        elif m := re.match(r"(\d+)/\d+ episode\(s\) flagged", message):
            covered = len(by_episode) >= int(m.group(1))
        elif m := re.match(r"[\w.]+\[(\d+)\]: stuck/static in", message):
            covered = any(f["metric"] == "static_dimension" and f"dimension {m.group(1)} " in f["message"]
                          for f in flags)
        elif "no image/video features" in message:
            covered = images == []  # calibra's summary says so: images none
        else:
            covered = False
        if not covered:
            unmatched.append(message)
    assert not unmatched, f"lerobot-doctor found what calibra did not: {unmatched}"
