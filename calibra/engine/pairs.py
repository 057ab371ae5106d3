"""Metrics between episodes, which no per-episode macro can compute: near-duplicate pairs and each
episode's nearest neighbour, in the standardised space of the ``action_signature`` feature."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from calibra.engine import kernels
from calibra.engine import workspace as ws
from calibra.lazy import np, pa
from calibra.metrics.neighbours import pairs_and_nearest

if TYPE_CHECKING:
    import polars as pl

# Two episodes whose signatures differ by less than this RMS, in units of each element's standard
# deviation over the dataset, are near-duplicates: a replayed or copied demonstration, not a new one.
NEAR_DUPLICATE_RMS = 0.05
FEATURE = "action_signature"


def _matrix(column: pa.Array) -> np.ndarray:
    """A list column as an (episodes, width) matrix at its longest width, in the column's float
    type (standardising makes the float64 copy): NaN rows where NULL or of another width."""
    x, _, width = kernels.widest_rows(column)
    return np.full((len(column), width), np.nan) if x is None else x


def write_pairs(folder: Path, metrics: pl.DataFrame) -> None:
    """Write near_duplicates.parquet and episode_neighbours.parquet from the signature feature of
    ``metrics``, the per-episode table the materialiser just wrote (reading it back from Parquet
    held five times the column's size: 350 MB at 20,000 episodes)."""
    ids = metrics["episode_index"].to_numpy()
    has_feature = FEATURE in metrics.columns  # absent when its macro is not loaded
    matrix = _matrix(metrics[FEATURE].to_arrow()) if has_feature else np.empty((len(ids), 0))
    width = matrix.shape[1]
    pairs, nearest = pairs_and_nearest(matrix, NEAR_DUPLICATE_RMS) if width else ([], np.full(len(ids), np.nan))
    ws.write_parquet(folder / ws.NEAR_DUPLICATES_PARQUET, pa.table({
        "episode_a": pa.array([int(ids[i]) for i, _, _ in pairs], pa.int64()),
        "episode_b": pa.array([int(ids[j]) for _, j, _ in pairs], pa.int64()),
        "distance": pa.array([d for _, _, d in pairs], pa.float64()),
        "threshold": pa.array([NEAR_DUPLICATE_RMS] * len(pairs), pa.float64()),
    }))
    ws.write_parquet(folder / ws.EPISODE_NEIGHBOURS_PARQUET, pa.table({
        "episode_index": pa.array(ids.tolist(), pa.int64()),
        "nearest_distance": pa.array([None if not np.isfinite(d) else float(d) for d in nearest], pa.float64()),
    }))
