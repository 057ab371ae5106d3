"""The demo's planted defects, each named by the metric meant for it (what the README claims)."""

import json

import calibra
from calibra.synth.demo import build_demo

MEANT = {"dropped_frames": "dropout_rate", "jerk_spikes": "jerk_spike_rate", "stuck_joint": "stuck_joint_fraction",
         "timestamp_jitter": "jitter_cv", "near_duplicate": "near_duplicate"}


def test_every_planted_defect_is_flagged_by_its_metric(home):
    root = build_demo()  # the default demo: 60 episodes, every defect kind
    manifest = json.loads((root / "calibra_defects.json").read_text())
    with calibra.open(root) as ds:
        flags = ds.sql("SELECT episode_index, metric FROM flags WHERE scope = 'episode'").rows()
    flagged = {}
    for ep, metric in flags:
        flagged.setdefault(metric, set()).add(ep)
    for kind, metric in MEANT.items():
        planted = {int(ep) for ep, entry in manifest.items() if kind in entry["defects"]}
        assert planted and planted <= flagged.get(metric, set()), f"{kind}: {planted - flagged.get(metric, set())}"
        clean = flagged.get(metric, set()) - {int(ep) for ep in manifest}
        assert not clean, f"{metric} flags clean episodes {sorted(clean)}"
