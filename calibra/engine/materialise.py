"""Materialise ``episode_metrics.parquet`` incrementally, one DuckDB pass per input view.

A column is reused when its macro version is unchanged; an episode's row is reused when the
files it came from are unchanged (``source_key``). So an unchanged dataset recomputes nothing,
a version bump recomputes that column for every episode, and a new episode file computes that
episode only.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from itertools import groupby
from pathlib import Path
from typing import TYPE_CHECKING

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from calibra import __version__
from calibra.engine import bootstrap, catalog
from calibra.engine import workspace as ws
from calibra.engine.macros import Macro

if TYPE_CHECKING:
    import polars as pl

STATE_KEY = "calibra.materialisation"
# Frames per pass over a per-episode view (trajectories): bounds the memory of its list aggregates.
BATCH_FRAMES = 262144
SOURCE_KEY = "_source_key"


@dataclass
class Materialisation:
    """What a run computed and what it reused, for reports to say."""

    reused_columns: list[str] = field(default_factory=list)
    recomputed_columns: list[str] = field(default_factory=list)
    computed_episodes: int = 0
    reused_episodes: int = 0
    dropped_episodes: int = 0
    passes: int = 0

    def as_dict(self) -> dict:
        return self.__dict__.copy()


def _previous(path: Path):
    import polars as pl  # imported on use: the warm path never materialises

    if not path.exists():
        return None, {}
    return pl.read_parquet(path), ws.read_parquet_metadata(path, STATE_KEY) or {}


def _ranges(frames: pl.DataFrame, episodes: list[int] | None, budget: int) -> list[tuple[int, int]]:
    """Contiguous (first, last) episode ranges of about ``budget`` frames each."""
    import polars as pl  # imported on use: the warm path never materialises

    if episodes is not None:
        frames = frames.filter(pl.col("episode_index").is_in(episodes))
    ids, counts = frames["episode_index"].to_list(), frames["n_frames"].to_list()
    ranges, start, total = [], None, 0
    for ep, n in zip(ids, counts, strict=True):
        if start is None:
            start = ep
        total += n
        if total >= budget:
            ranges.append((start, ep))
            start, total = None, 0
    if start is not None:
        ranges.append((start, ids[-1]))
    return ranges


def _run_pass(con, view: str, metrics: list[Macro], episodes: list[int] | None,
              frames: pl.DataFrame) -> pl.DataFrame:
    import polars as pl  # imported on use: the warm path never materialises

    per_episode = view in catalog.EPISODE_GRAIN_VIEWS
    sql = catalog.render("analyzer_pass", view=view, metrics=metrics, filtered=episodes is not None,
                         grouped=not per_episode, ranged=per_episode)
    params = {"episodes": episodes} if episodes is not None else {}
    if not per_episode:
        return pl.from_arrow(con.sql(sql, params=params).to_arrow_table())
    parts = [pl.from_arrow(con.sql(sql, params={**params, "first": a, "last": b}).to_arrow_table())
             for a, b in _ranges(frames, episodes, BATCH_FRAMES)]
    return pl.concat(parts, how="vertical_relaxed") if parts else pl.from_arrow(
        con.sql(sql, params={**params, "first": 0, "last": -1}).to_arrow_table())


def _key(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def materialise(con: duckdb.DuckDBPyConnection, folder: Path, macros: dict[str, Macro], info: dict,
                on_step=None) -> Materialisation:
    """Bring ``episode_metrics.parquet`` up to date, then ``dataset_metrics.parquet``. The file
    holds every macro's column, scalars and vector features alike, so each view is scanned once;
    the episode_metrics and episode_features views show the two kinds apart.

    Args:
        con: a catalog connection with the landing views defined.
        folder: the dataset's workspace folder.
        macros: the registry (name -> Macro).
        info: dataset.json; a change of columns, options or fps makes every value stale.
        on_step: called with a description of each pass.
    """
    import polars as pl  # imported on use: the warm path never materialises

    report = Materialisation()
    episodes = pl.from_arrow(pq.read_table(folder / ws.EPISODES_PARQUET,
                                           columns=["episode_index", "source_key", "n_frames"]))
    current = episodes.select("episode_index", pl.col("source_key").alias(SOURCE_KEY))
    frames = episodes.select("episode_index", "n_frames").sort("episode_index")
    # What every value depends on besides the episode's own files (which source_key covers).
    # The calibra version stands for the numpy definitions the trajectory macros call.
    context = _key([info["steps"]["columns"], info["options"], info["fps"], info.get("gripper_dims"), __version__])
    constants = _key(con.sql(catalog.render("relative_constants")).fetchall())
    path = folder / ws.EPISODE_METRICS_PARQUET
    result, changed = _materialise_table(con, path, macros, current, frames, context, constants, report, on_step)
    if changed or not (folder / ws.DATASET_METRICS_PARQUET).exists():
        write_dataset_metrics(folder, result, {n: m for n, m in macros.items() if m.table == "episode_metrics"})
    return report


def _materialise_table(con, path: Path, macros: dict[str, Macro], current: pl.DataFrame, frames: pl.DataFrame,
                       context: str, constants: str, report: Materialisation, on_step) -> tuple[pl.DataFrame, bool]:
    import polars as pl  # imported on use: the warm path never materialises

    previous, state = _previous(path)
    if previous is not None and state.get("context") != context:
        previous, state = None, {}  # other columns or options: nothing previous applies
    versions = state.get("versions", {})

    if previous is not None:
        unchanged = current.join(previous.select("episode_index", SOURCE_KEY), on=["episode_index", SOURCE_KEY])
        kept_ids = set(unchanged["episode_index"].to_list())
        dropped = previous.height - previous.join(current, on="episode_index").height
    else:
        kept_ids, dropped = set(), 0
    dirty = sorted(set(current["episode_index"].to_list()) - kept_ids)
    report.reused_episodes, report.computed_episodes, report.dropped_episodes = len(kept_ids), len(dirty), dropped
    dataset_changed = bool(dirty or dropped) or state.get("constants") != constants

    def is_stale(m: Macro) -> bool:
        return (previous is None or versions.get(m.name) != m.version or m.name not in previous.columns
                or (m.relative and dataset_changed))

    result = current
    recomputed = []
    # One pass per input view: every analyzer's metrics over the same frames share one scan.
    key = lambda m: m.view  # noqa: E731
    for view, group in groupby(sorted(macros.values(), key=key), key=key):
        group = list(group)
        stale = [m for m in group if is_stale(m)]
        fresh = [m for m in group if m not in stale]
        recomputed += [m.name for m in stale]
        report.recomputed_columns += [m.name for m in stale]
        report.reused_columns += [m.name for m in fresh]
        if stale:
            if on_step:
                on_step(f"{view}: computing {', '.join(m.name for m in stale)} for every episode")
            result = result.join(_run_pass(con, view, stale, None, frames), on="episode_index", how="left")
            report.passes += 1
        if fresh:
            old = previous.filter(pl.col("episode_index").is_in(list(kept_ids))).select(
                "episode_index", *[m.name for m in fresh])
            if dirty:
                if on_step:
                    on_step(f"{view}: computing {len(dirty)} new or changed episodes")
                new = _run_pass(con, view, fresh, dirty, frames)
                old = pl.concat([old, new.cast(old.schema)], how="vertical_relaxed")
                report.passes += 1
            result = result.join(old, on="episode_index", how="left")

    changed = bool(recomputed or dirty or dropped or previous is None)
    if changed:
        ws.write_parquet(path, result.sort("episode_index").to_arrow(), {STATE_KEY: {
            "versions": {m.name: m.version for m in macros.values()},
            "context": context, "constants": constants}})
    return result, changed


def _nullable(values) -> pa.Array:
    values = np.asarray(values, dtype=np.float64)
    return pa.array(values, pa.float64(), mask=~np.isfinite(values))


def write_dataset_metrics(folder: Path, metrics: pl.DataFrame, macros: dict[str, Macro]) -> None:
    import polars as pl  # imported on use: the warm path never materialises

    rows = {"metric": [], "mean": [], "ci_low": [], "ci_high": [], "n_episodes": [], "version": []}
    for m in macros.values():
        values = metrics[m.name].cast(pl.Float64).to_numpy() if m.name in metrics.columns else np.array([])
        values = values[np.isfinite(values)]
        mean, low, high = bootstrap.mean_interval(values)
        for k, v in zip(rows, (m.name, mean, low, high, int(values.size), m.version), strict=True):
            rows[k].append(v)
    table = pa.table({
        "metric": pa.array(rows["metric"], pa.string()),
        # NULL, not NaN, where no episode defines the metric: SQL's NULL rules then apply.
        "mean": _nullable(rows["mean"]),
        "ci_low": _nullable(rows["ci_low"]),
        "ci_high": _nullable(rows["ci_high"]),
        "n_episodes": pa.array(rows["n_episodes"], pa.int64()),
        "version": pa.array(rows["version"], pa.int32()),
    })
    ws.write_parquet(folder / ws.DATASET_METRICS_PARQUET, table)
