"""calibra cure on a landed dataset: each episode's actions and states smoothed, resampled onto a
uniform grid and trimmed of its static ends (calibra.transforms.cure), written as LeRobot v3.0 or
one .npz per episode with cure_manifest.json, then audited against the source."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

from calibra.dataset import Dataset
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import np, pa
from calibra.transforms import cure as cure_steps
from calibra.transforms import output
from calibra.transforms.episode_arrays import EpisodeArrays, episodes
from calibra.transforms.videos import absent_features

FORMATS = ("lerobot", "npz")
MANIFEST = "cure_manifest.json"
# The metrics each remedy is meant to move; the before / after table shows these first.
MEANT = {
    "smooth": ("jerk_spike_rate", "vel_disc_rate", "ldlj", "sparc"),
    "interpolate": ("dropout_rate", "implied_dropout_rate", "jitter_cv", "frame_index_gaps", "median_dt_s"),
    "trim": ("static_fraction", "n_frames"),
}
SAME_GRID_S = 1e-6  # resampled timestamps this close to the source's: the grid did not change
BOOKKEEPING = ("timestamp", "frame_index", "episode_index", "index", "task_index")


@dataclass
class CureOptions:
    remedies: list[str] = field(default_factory=lambda: list(cure_steps.REMEDIES))
    window: int | None = None  # frames; default cure_steps.window_for(rate)
    order: int = cure_steps.ORDER
    smooth_every_frame: bool = False
    spike_mads: float = cure_steps.SPIKE_MADS
    hz: float | None = None  # the grid's rate; default each episode's declared rate
    quat_dims: list[int] = field(default_factory=list)  # first action dimension of each quaternion block
    interpolant: str = "linear"
    trim_threshold: float = cure_steps.TRIM_THRESHOLD
    min_length: int = cure_steps.MIN_LENGTH


def check_options(ds: Dataset, o: CureOptions) -> None:
    unknown = [r for r in o.remedies if r not in cure_steps.REMEDIES]
    if unknown or not o.remedies:
        raise BadInput(",".join(o.remedies) or "''", f"--remedy takes any of {', '.join(cure_steps.REMEDIES)}")
    width = int(ds.info.get("action_dim") or 0)
    if not width:
        raise BadInput(ds.info["source"], "has no actions to cure")
    for q in o.quat_dims:
        if not 0 <= q <= width - 4:
            raise BadInput(ds.info["source"], f"--quat-dims {q}: a quaternion needs dimensions {q}-{q + 3} and the "
                                              f"action has {width} (0-{width - 1})")
    if o.window is not None and (o.window <= o.order or o.window % 2 == 0):
        raise BadInput(str(o.window), f"--window must be odd and longer than --order {o.order}")
    if o.hz is not None and o.hz <= 0:
        raise BadInput(str(o.hz), "--hz must be positive")


def state_grippers(ds: Dataset) -> list[int]:
    """The state dimensions named gripper (the action's come from the landing)."""
    for f in ds.info["features"]:
        if f["kind"] == "state" and f.get("names") and all(isinstance(n, str) for n in f["names"]):
            return [i for i, n in enumerate(f["names"]) if "gripper" in n.lower()]
    return []


def _rates(ds: Dataset) -> dict[int, float]:
    rows = ds.sql("SELECT episode_index, fps FROM episodes").to_dicts()
    return {int(r["episode_index"]): float(r["fps"] or ds.info.get("fps") or 0) for r in rows}


def cure_episode(e: EpisodeArrays, o: CureOptions, hz: float, grip_a, grip_s, ranges=(None, None)) -> dict:
    """One episode's cured arrays and its manifest entry; ``ranges``: the action's and the state's
    range per dimension over the dataset (what a spike is measured against)."""
    t, action, state = e.t, e.action, e.state
    entry = {"frames_before": len(t), "rate_before": _measured_rate(t), "remedies": [], "spikes_replaced": 0,
             "trimmed_start": 0, "trimmed_end": 0}
    if not e.complete or not (np.isfinite(action).all() and np.isfinite(state).all()):
        entry.update(frames_after=len(t), rate_after=entry["rate_before"], skipped="missing or non-finite values")
        return {"t": t, "action": action, "state": state, "entry": entry, "rows": np.arange(len(t))}
    rows = np.arange(len(t))  # which source frame each output frame is, while the grid is the source's
    if "smooth" in o.remedies:
        window = o.window or cure_steps.window_for(hz or entry["rate_before"] or 30.0, o.order)
        entry["window"] = cure_steps.fitted_window(window, len(t))
        action, na = cure_steps.smooth(action, window, o.order, grip_a, o.smooth_every_frame, o.spike_mads, ranges[0])
        state, ns = cure_steps.smooth(state, window, o.order, grip_s, o.smooth_every_frame, o.spike_mads, ranges[1])
        for q in o.quat_dims:
            action[:, q:q + 4] /= np.linalg.norm(action[:, q:q + 4], axis=1, keepdims=True)
        entry["remedies"].append("smooth")
        entry["spikes_replaced" if not o.smooth_every_frame else "values_smoothed"] = na + ns
    if "interpolate" in o.remedies and len(t) >= 2:
        new_t = cure_steps.grid(t, hz)
        if len(new_t) != len(t) or np.abs(new_t - t).max() > SAME_GRID_S:
            action = cure_steps.interpolate(t, action, new_t, o.quat_dims, grip_a, o.interpolant)
            state = cure_steps.interpolate(t, state, new_t, (), grip_s, o.interpolant)
            t, rows = new_t, None
        entry["remedies"].append("interpolate")
    if "trim" in o.remedies:
        first, stop = cure_steps.static_ends(action, o.trim_threshold, o.min_length)
        entry.update(trimmed_start=first, trimmed_end=len(t) - stop)
        t, action, state = t[first:stop], action[first:stop], state[first:stop]
        rows = rows[first:stop] if rows is not None else None
        entry["remedies"].append("trim")
    entry.update(frames_after=len(t), rate_after=_measured_rate(t))
    return {"t": t, "action": action, "state": state, "entry": entry, "rows": rows}


def _check_quaternions(ds: Dataset, arrays: list[EpisodeArrays], quat_dims: list[int]) -> None:
    """Each --quat-dims block holds unit quaternions (else SLERP and renormalising would wreck it)."""
    for q in quat_dims:
        norms = np.concatenate([np.linalg.norm(e.action[:, q:q + 4], axis=1) for e in arrays if e.complete])
        norms = norms[np.isfinite(norms)]
        if norms.size and np.abs(np.median(norms) - 1) > 1e-2:
            raise BadInput(ds.info["source"], f"--quat-dims {q}: action values {q}-{q + 3} are not unit quaternions "
                                              f"(median norm {np.median(norms):.3g})")


def _ranges(parts: list[np.ndarray]) -> np.ndarray | None:
    """Each dimension's range over the episodes (NaN-free ones) that have it."""
    parts = [p for p in parts if p is not None and p.size and np.isfinite(p).all()]
    if not parts:
        return None
    return np.max([p.max(axis=0) for p in parts], axis=0) - np.min([p.min(axis=0) for p in parts], axis=0)


def _measured_rate(t: np.ndarray) -> float | None:
    return float(1.0 / np.median(np.diff(t))) if len(t) > 1 and np.median(np.diff(t)) > 0 else None


def _like(values: np.ndarray, column: pa.ChunkedArray) -> pa.Array:
    t = column.type
    base = t.value_type if pa.types.is_list(t) or pa.types.is_fixed_size_list(t) else pa.float32()
    return pa.FixedSizeListArray.from_arrays(pa.array(values.ravel(), type=base), values.shape[1])


def _write_lerobot(ds: Dataset, cured: dict, out: Path, grid_changed: bool) -> dict:
    lerobot = ds.info["format"] == "lerobot"
    action_key = ds.info["action_key"] if lerobot else "action"
    state_key = (ds.info["state_key"] if lerobot else "observation.state") if ds.info.get("state_dim") else None
    media = sorted({f["name"] for f in ds.info["features"] if f["kind"] in ("video", "image")}
                   | set(ds.info.get("image_columns") or []))
    sources = (ds.info["action_key"], ds.info["state_key"])  # the source's names for action and state
    others = [f["name"] for f in ds.info["features"]
              if f["name"] not in (*sources, *BOOKKEEPING) and f["name"] not in media]

    def transform(ep: int, table: pa.Table) -> pa.Table:
        c = cured[ep]
        n = len(c["t"])
        columns = {}
        for name in table.column_names:
            if name == action_key:
                columns[name] = _like(c["action"], table[name])
            elif name == state_key and c["state"].shape[1]:
                columns[name] = _like(c["state"], table[name])
            elif name == "timestamp":
                columns[name] = pa.array(c["t"] - (c["t"][0] if n else 0.0), table.schema.field(name).type)
            elif name in ("frame_index", "index"):
                columns[name] = pa.array(np.arange(n, dtype=np.int64), table.schema.field(name).type)
            elif name in ("episode_index", "task_index"):
                columns[name] = pa.array(np.full(n, table[name][0].as_py()), table.schema.field(name).type)
            elif c["rows"] is not None:  # the source's grid: its other columns still line up
                columns[name] = table[name].take(pa.array(c["rows"]))
        return pa.table(columns)

    # A new grid (interpolation) no longer lines up with the videos, images and other columns;
    # on the source's grid only the videos whose files are not there go (LeRobot would fetch them).
    if not lerobot:  # another format is exported from the steps view: action, state and the clock
        dropped = {k: f"not carried over from {ds.info['format']} (the export holds action, state and the clock)"
                   for k in (*media, *others)}
    elif grid_changed:
        dropped = {k: "the new frame grid no longer lines up with it" for k in (*media, *others)}
    else:
        dropped = {k: "the source has no file of it for most episodes" for k in absent_features(ds)}
    offsets = {ep: float(c["t"][0]) for ep, c in cured.items() if len(c["t"])} if not grid_changed else {}
    written = ds.export(sorted(cured), out, "v3.0", transform=transform, features={k: None for k in dropped},
                        video_offsets=offsets)
    return {**written, "features_dropped": dropped}


def cure(ds: Dataset, out, options: CureOptions | None = None, fmt: str = "lerobot", on_episode=None) -> dict:
    """Cure every episode of ``ds`` into ``out``; return the manifest (cure_manifest.json).
    ``on_episode(done, total)`` reports progress."""
    o = options or CureOptions()
    if fmt not in FORMATS:
        raise BadInput(fmt, f"--format is one of {', '.join(FORMATS)}")
    out = output.check_new(out)
    check_options(ds, o)
    rates = _rates(ds)
    if "interpolate" in o.remedies and o.hz is None and not all(rates.values()):
        raise BadInput(ds.info["source"], "declares no control rate to resample at: pass --hz")
    grip_a, grip_s = list(ds.info.get("gripper_dims") or []), state_grippers(ds)
    arrays = list(episodes(ds))
    _check_quaternions(ds, arrays, o.quat_dims)
    ranges = (_ranges([e.action for e in arrays if e.complete]), _ranges([e.state for e in arrays if e.complete]))
    cured, total = {}, len(arrays)
    for i, e in enumerate(arrays):
        hz = o.hz or rates.get(e.episode) or ds.info.get("fps")
        cured[e.episode] = cure_episode(e, o, hz, grip_a, grip_s, ranges)
        if on_episode:
            on_episode(i + 1, total)
    grid_changed = any(c["rows"] is None for c in cured.values())
    with output.building(out) as folder:
        written = None
        if fmt == "lerobot":
            written = _write_lerobot(ds, cured, folder, grid_changed)
        else:
            output.write_npz(folder, {ep: {"actions": c["action"], "states": c["state"], "timestamps": c["t"]}
                                      for ep, c in cured.items()})
        manifest = _manifest(ds, o, fmt, cured, written, grid_changed, (grip_a, grip_s))
        ws.write_json(folder / MANIFEST, manifest)
    return manifest


def _manifest(ds: Dataset, o: CureOptions, fmt: str, cured: dict, written: dict | None, grid_changed: bool,
              grippers: tuple[list[int], list[int]]) -> dict:
    grip_a, grip_s = grippers
    entries = {str(ep): c["entry"] for ep, c in cured.items()}
    manifest = {
        "source": ds.info["source"], "format": fmt, "options": asdict(o),
        "gripper_dims": {"action": grip_a, "state": grip_s}, "grid_changed": grid_changed,
        "features_dropped": written["features_dropped"] if written else {},
        "frames_before": sum(e["frames_before"] for e in entries.values()),
        "frames_after": sum(e["frames_after"] for e in entries.values()),
        "episodes_skipped": [int(ep) for ep, e in entries.items() if e.get("skipped")],
        "per_episode": entries,
    }
    if written:
        manifest["episode_map"] = {str(k): v for k, v in written["episode_map"].items()}
    return manifest
