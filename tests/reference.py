"""Plain numpy versions of the shipped macros' definitions, read straight from the Parquet files
with pyarrow, so tests can hold the SQL against an independent computation."""

from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq


def frame_files(root: Path, action_key: str | None = None) -> list[Path]:
    """Data files by LeRobot's naming that hold frames (an episode_index and, if named, the action)."""
    files = sorted(list(root.glob("data/*/episode_*.parquet")) + list(root.glob("data/*/file-*.parquet")))
    wanted = {"episode_index"} | ({action_key} if action_key else set())
    return [f for f in files if wanted <= set(pq.read_schema(f).names)]


def frames_by_episode(files: list[Path], fps: float, vectors: tuple[str, ...] = ()) -> dict[int, dict]:
    """episode_index -> {'frame_index', 'timestamp', *vectors} read with pyarrow, sorted by
    frame_index; each vector column as a (T, D) float array (float32 values, as stored)."""
    out: dict[int, dict] = {}
    for f in files:
        cols = pq.read_schema(f).names
        wanted = [c for c in ("episode_index", "frame_index", "timestamp", *vectors) if c in cols]
        t = pq.read_table(f, columns=wanted)
        for ep in pc.unique(t["episode_index"]).to_pylist():
            sub = t.filter(pc.equal(t["episode_index"], ep))
            fi = sub["frame_index"].to_numpy().astype(np.int64)
            ts = (sub["timestamp"].to_numpy().astype(np.float64) if "timestamp" in wanted else fi / fps)
            order = np.argsort(fi, kind="stable")
            e = out.setdefault(int(ep), {"frame_index": [], "timestamp": [], **{v: [] for v in vectors}})
            e["frame_index"].append(fi[order])
            e["timestamp"].append(ts[order])
            for v in vectors:
                values = np.array(sub[v].to_pylist(), dtype=np.float32).astype(np.float64)
                e[v].append(values[order])
    return {ep: {k: np.concatenate(v) for k, v in e.items()} for ep, e in out.items()}


def jitter_cv(timestamp: np.ndarray) -> float:
    dt = np.diff(timestamp)
    if dt.size < 2 or dt.mean() == 0:
        return float("nan")
    return float(dt.std(ddof=1) / dt.mean())


def dropout_rate(timestamp: np.ndarray, fps: float) -> float:
    ratio = np.diff(timestamp) / (1.0 / fps)
    rounded = np.sign(ratio) * np.floor(np.abs(ratio) + 0.5)  # SQL's round: halves away from zero
    missing = np.maximum(rounded - 1, 0).sum()
    return float(missing / (timestamp.size + missing))
