"""calibra corrupt: plant known defects in a copy of a dataset, audit both, and say whether each
metric meant for a planted defect moved, in its worse direction, by more than its bootstrap
interval. The writing is calibra.synth.corrupt's, the comparison calibra.reports.corruption's;
this module joins them. A source in another format (HDF5, RLDS, MCAP) is first exported as a
LeRobot dataset, the baseline both audits compare, so the conversion itself cannot move a metric."""

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

from calibra.dataset import Dataset, open_dataset
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.reports.corruption import reaction
from calibra.synth.corrupt import Corruption, write_corrupted

# The metric each defect is meant to move.
INTENDED = {
    "drop_frames": ("dropout_rate", "implied_dropout_rate"),
    "inject_spikes": ("jerk_spike_rate",),
    "add_jitter_ms": ("jitter_cv",),
    "freeze_joint": ("stuck_joint_fraction",),
    "action_noise": ("ldlj", "sparc"),
    "add_latency": ("action_obs_lag",),
    "rate_factor": ("median_dt_s",),
    # Moves where the actions sit: command_offset sees it where action and state differ in width;
    # with equal widths the action reads as a position target, and nothing can tell a bias there.
    "action_bias": (),
}


def _planted(c: Corruption) -> list[str]:
    asked = {"drop_frames": c.drop_frames > 0, "inject_spikes": c.inject_spikes > 0,
             "add_jitter_ms": c.add_jitter_ms > 0, "freeze_joint": c.freeze_joint is not None,
             "action_noise": c.action_noise > 0, "add_latency": c.add_latency > 0,
             "rate_factor": c.rate_factor != 1.0, "action_bias": False}
    return [k for k in INTENDED if asked[k]]


def default_out(ds: Dataset, c: Corruption, workspace) -> Path:
    digest = hashlib.sha256(json.dumps([ds.info["identity"], asdict(c)]).encode()).hexdigest()[:8]
    return ws.home(workspace) / "corrupted" / f"{ds.workspace.name}-{digest}"


def _check(source: str, corruption: Corruption, info: dict) -> None:
    if corruption.freeze_joint is not None:
        dims = int(info.get("state_dim") or 0)
        if not dims:
            raise BadInput(source, "--freeze-joint needs a state, and this dataset has none "
                                   "(name one with --state-key)")
        if not 0 <= corruption.freeze_joint < dims:
            raise BadInput(source, f"--freeze-joint {corruption.freeze_joint}: the state has {dims} dimensions "
                                   f"(0-{dims - 1})")


def _lerobot_baseline(original: Dataset, out: Path, workspace, on_step) -> Dataset:
    """The source as a LeRobot dataset beside the corrupted copy (made once, then reused)."""
    base = out.with_name(out.name + ".baseline")
    if not (base / "meta" / "info.json").exists():
        if on_step:
            on_step(f"exporting {original.info['format']} as LeRobot to {base}")
        episodes = [r[0] for r in original.con.execute("SELECT episode_index FROM episodes ORDER BY 1").fetchall()]
        original.export(episodes, base)
    return open_dataset(base, workspace, on_step=on_step)


def corrupt(source: str, corruption: Corruption, out: Path | None = None, workspace=None, on_step=None,
            source_options: dict | None = None, **keys) -> dict:
    """Write a corrupted copy of ``source``, audit both, and compare every metric.

    Args:
        source: a dataset in any format calibra reads (folder, file or Hub ID).
        corruption: the defects to plant.
        out: the corrupted copy's folder (default under the workspace, named by the corruption).
        workspace: overrides $CALIBRA_HOME.
        on_step: progress callback.
        source_options: how to read a source that is not LeRobot (``format``, ``fps``, topics…).
        **keys: action_key, state_key.

    Returns:
        ``{"original", "corrupted", "corruption", "metrics": [...], "intended": {...}, "all_reacted"}``;
        ``baseline`` too where the source was exported as LeRobot first.
    """
    if not corruption.any():
        raise BadInput(source, "no corruption asked for: give --drop-frames, --inject-spikes, --add-jitter-ms, "
                               "--freeze-joint, --action-noise, --action-bias, --add-latency or --rate-factor")
    original = open_dataset(source, workspace, on_step=on_step, source_options=source_options, **keys)
    try:
        _check(source, corruption, original.info)
    except BadInput:
        original.close()
        raise
    out = Path(out) if out else default_out(original, corruption, workspace)
    marker = out / "calibra_corruption.json"
    if out.exists() and not (marker.exists() and json.loads(marker.read_text()) == asdict(corruption)):
        original.close()
        raise BadInput(out, "already exists and is not this corruption's copy; choose another --out or remove it")
    baseline = None
    if original.info["format"] != "lerobot":
        try:
            baseline = _lerobot_baseline(original, out, workspace, on_step)
        finally:
            original.close()
        original, keys = baseline, {}
    info = original.info
    if not out.exists():
        if on_step:
            on_step(f"writing the corrupted copy to {out}")
        write_corrupted(Path(info["root"]), out, corruption, [Path(f) for f in info["steps"]["files"]],
                        info["action_key"], info["state_key"])
    corrupted = open_dataset(out, workspace, on_step=on_step, **keys)
    try:
        rows = reaction(original, corrupted)
    finally:
        corrupted.close()
        original.close()
    by_metric = {r["metric"]: r for r in rows}
    intended = {}
    for defect in _planted(corruption):
        checks = {}
        for metric in INTENDED[defect]:
            row = by_metric.get(metric)
            measurable = row is not None and row["reacted"] is not None
            checks[metric] = "reacted" if measurable and row["reacted"] else (
                "not measurable" if not measurable else "did not react")
        intended[defect] = checks
    ok = all(any(v == "reacted" for v in checks.values()) or all(v == "not measurable" for v in checks.values())
             for checks in intended.values())
    for r in rows:
        r["intended_for"] = [d for d in intended if r["metric"] in INTENDED[d]]
    result = {"original": str(original.workspace), "corrupted": str(out), "corruption": asdict(corruption),
              "metrics": rows, "intended": intended, "all_reacted": ok}
    if baseline is not None:
        result["baseline"] = str(baseline.info["root"])
    return result
