"""Write a corrupted copy of a LeRobot dataset (same layout), with known defects planted in every
episode, so each metric can be shown to react to the defect it is meant for.

Data files are rewritten column by column (image bytes are copied as they are, never decoded);
meta/ is copied with the per-episode lengths and totals brought in line with the new data; videos/
is linked, not copied.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

from calibra.adapters import lerobot_layout as layout
from calibra.errors import BadInput
from calibra.lazy import np, pa, pq

# A spike moves one action dimension by this fraction of its range over the episode.
SPIKE_FRACTION_OF_RANGE = 0.25


@dataclass
class Corruption:
    drop_frames: float = 0.0  # fraction of each episode's frames removed (timestamps kept: gaps)
    inject_spikes: float = 0.0  # fraction of frames given an action spike
    add_jitter_ms: float = 0.0  # std of Gaussian noise added to timestamps, in ms
    freeze_joint: int | None = None  # state dimension held constant over the end of each episode
    freeze_fraction: float = 0.7  # how much of each episode, from the end, the joint is frozen for
    seed: int = 0
    # Shifts that make another domain of the same data (sim2real's severity sweeps):
    action_noise: float = 0.0  # Gaussian noise on every action value, in standard deviations of its dimension
    action_bias: float = 0.0  # a constant added to every action value, in standard deviations of its dimension
    add_latency: int = 0  # frames the state arrives late against the actions (its first frame repeats)
    rate_factor: float = 1.0  # the clock runs this many times faster: timestamps / f, fps x f

    def any(self) -> bool:
        return bool(self.drop_frames or self.inject_spikes or self.add_jitter_ms or self.freeze_joint is not None
                    or self.action_noise or self.action_bias or self.add_latency or self.rate_factor != 1.0)


def _vectors(column: pa.ChunkedArray) -> np.ndarray:
    return np.array(column.to_pylist(), dtype=np.float64)


def _like(values: np.ndarray, column: pa.ChunkedArray) -> pa.Array:
    """``values`` (T, D) back in the type the column had (fixed or variable list, float32 or 64)."""
    t = column.type
    flat = pa.array(values.ravel(), type=t.value_type)
    if pa.types.is_fixed_size_list(t):
        return pa.FixedSizeListArray.from_arrays(flat, t.list_size)
    offsets = pa.array(np.arange(0, values.size + 1, values.shape[1], dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, flat, type=t)


def _delay(x: np.ndarray, k: int) -> np.ndarray:
    """``x`` k frames later: x'[t] = x[t - k], the first frame held for the first k."""
    k = min(int(k), len(x))
    return np.vstack([np.repeat(x[:1], k, axis=0), x[: len(x) - k]]) if k else x


def _shift(t: pa.Table, c: Corruption, rng, action_key, state_key, std: np.ndarray | None) -> pa.Table:
    """Noise and bias on the actions, latency on the state (the domain-shift defects)."""
    if c.add_latency and state_key in t.column_names and t.num_rows:
        s = _delay(_vectors(t[state_key]), c.add_latency)
        t = t.set_column(t.column_names.index(state_key), state_key, _like(s, t[state_key]))
    if not (c.action_noise or c.action_bias) or action_key not in t.column_names:
        return t
    a = _vectors(t[action_key])
    if not a.size:
        return t
    scale = std if std is not None and std.shape == (a.shape[1],) else a.std(axis=0)
    if c.action_noise:
        a = a + rng.normal(0.0, 1.0, size=a.shape) * c.action_noise * scale
    if c.action_bias:
        a = a + c.action_bias * scale
    return t.set_column(t.column_names.index(action_key), action_key, _like(a, t[action_key]))


def _action_std(files: list[Path], action_key: str) -> np.ndarray | None:
    """Each action dimension's standard deviation over the whole dataset (what noise and bias scale by)."""
    parts = [_vectors(pq.read_table(f, columns=[action_key])[action_key]) for f in files]
    parts = [p for p in parts if p.size]
    return np.vstack(parts).std(axis=0) if parts else None


def _corrupt_episode(t: pa.Table, c: Corruption, rng, action_key, state_key, std=None) -> pa.Table:
    t = _shift(t, c, rng, action_key, state_key, std)
    n = t.num_rows
    if c.drop_frames and n > 4:
        drop = rng.choice(np.arange(1, n - 1), size=int(round(c.drop_frames * n)), replace=False)
        t = t.take(pa.array(np.setdiff1d(np.arange(n), drop)))
        n = t.num_rows
        t = t.set_column(t.column_names.index("frame_index"), "frame_index",
                         pa.array(np.arange(n, dtype=np.int64)))
    if c.inject_spikes and action_key in t.column_names:
        a = _vectors(t[action_key])
        span = np.ptp(a, axis=0) if n else np.zeros(a.shape[1])
        moving = np.flatnonzero(span > 0)  # a spike on a dead dimension would make it live, not jerky
        if moving.size:
            frames = rng.choice(np.arange(n), size=max(1, int(round(c.inject_spikes * n))), replace=False)
            dims = rng.choice(moving, size=frames.size)
            a[frames, dims] += rng.choice([-1.0, 1.0], size=frames.size) * SPIKE_FRACTION_OF_RANGE * span[dims]
            t = t.set_column(t.column_names.index(action_key), action_key, _like(a, t[action_key]))
    if c.add_jitter_ms and "timestamp" in t.column_names:
        ts = t["timestamp"].to_numpy().astype(np.float64)
        noise = rng.normal(0.0, c.add_jitter_ms / 1000.0, size=n)
        # Each frame moves by at most 0.45 of its shorter interval: the clock jitters but never runs
        # backwards (a reordered clock is another defect, and it leaves the motion undefined).
        gaps = np.diff(ts) if n > 1 else np.zeros(0)
        room = 0.45 * np.minimum(np.r_[np.inf, gaps], np.r_[gaps, np.inf]) if n > 1 else np.zeros(n)
        ts = ts + np.clip(noise, -room, room)
        ts[0] = max(ts[0], 0.0)
        t = t.set_column(t.column_names.index("timestamp"), "timestamp",
                         pa.array(ts, type=t.schema.field("timestamp").type))
    if c.rate_factor != 1.0 and "timestamp" in t.column_names:
        ts = t["timestamp"].to_numpy().astype(np.float64) / c.rate_factor
        t = t.set_column(t.column_names.index("timestamp"), "timestamp",
                         pa.array(ts, type=t.schema.field("timestamp").type))
    if c.freeze_joint is not None and state_key in t.column_names:
        s = _vectors(t[state_key])
        if not 0 <= c.freeze_joint < s.shape[1]:
            raise BadInput(state_key, f"--freeze-joint {c.freeze_joint}: the state has {s.shape[1]} dimensions")
        if n:
            start = min(n - 1, int(round((1.0 - c.freeze_fraction) * n)))
            s[start:, c.freeze_joint] = s[start, c.freeze_joint]
            t = t.set_column(t.column_names.index(state_key), state_key, _like(s, t[state_key]))
    return t


def write_corrupted(root: Path, out: Path, corruption: Corruption, files: list[Path], action_key: str,
                    state_key: str | None) -> dict[int, int]:
    """Write the corrupted copy of the dataset at ``root`` to ``out``; return episode -> new length.

    Args:
        root: the LeRobot dataset.
        out: the folder to create (built under a temporary name and renamed).
        corruption: what to plant.
        files: the data files that hold frames (from the landing).
        action_key, state_key: the source columns of action and state.
    """
    if out.exists():
        raise BadInput(out, "already exists; choose another --out or remove it")
    tmp = out.with_name(f".{out.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    import pyarrow.compute as pc  # here, not at the top: importing it costs every command 70 ms

    rng = np.random.default_rng(corruption.seed)
    std = _action_std(files, action_key) if corruption.action_noise or corruption.action_bias else None
    lengths: dict[int, int] = {}
    try:
        # copyfile, not copy2: the source may be read-only, and meta/ is rewritten below
        shutil.copytree(root / "meta", tmp / "meta", copy_function=shutil.copyfile)
        for f in files:
            table = pq.read_table(f)
            parts = []
            for ep in pc.unique(table["episode_index"]).to_pylist():
                part = table.filter(pc.equal(table["episode_index"], ep)).sort_by("frame_index")
                part = _corrupt_episode(part, corruption, rng, action_key, state_key, std)
                lengths[int(ep)] = part.num_rows
                parts.append(part)
            target = tmp / f.relative_to(root)
            target.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(pa.concat_tables(parts) if parts else table, target)
        if (root / "videos").is_dir():
            os.symlink((root / "videos").resolve(), tmp / "videos")
        _rewrite_meta(tmp, lengths, corruption.rate_factor)
        (tmp / "calibra_corruption.json").write_text(json.dumps(asdict(corruption), indent=2))
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return lengths


def _rewrite_meta(root: Path, lengths: dict[int, int], rate_factor: float = 1.0) -> None:
    """Per-episode lengths, dataset index ranges, total_frames and fps, as the new data has them."""
    info_path = root / layout.INFO_PATH
    info = json.loads(info_path.read_text())
    info["total_frames"] = sum(lengths.values())
    info["fps"] = info["fps"] * rate_factor
    info_path.write_text(json.dumps(info, indent=4))
    jsonl = root / layout.EPISODES_JSONL
    if jsonl.exists():
        rows = [json.loads(line) for line in jsonl.read_text().splitlines() if line.strip()]
        for row in rows:
            row["length"] = lengths.get(int(row["episode_index"]), row.get("length"))
        jsonl.write_text("".join(json.dumps(r) + "\n" for r in rows))
    for path in sorted((root / layout.EPISODES_DIR).rglob("*.parquet")):
        t = pq.read_table(path)
        if "length" in t.column_names:
            new = [lengths.get(int(e), n) for e, n in zip(t["episode_index"].to_pylist(),
                                                          t["length"].to_pylist(), strict=True)]
            t = t.set_column(t.column_names.index("length"), "length", pa.array(new, pa.int64()))
        pq.write_table(t, path)
