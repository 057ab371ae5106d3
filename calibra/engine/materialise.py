"""Materialise ``episode_metrics.parquet`` incrementally, one DuckDB pass per input view.

A column is reused when its macro version is unchanged; an episode's row is reused when the
files it came from are unchanged (``source_key``). So an unchanged dataset recomputes nothing,
a version bump recomputes that column for every episode, and a new episode file computes that
episode only.
"""

from dataclasses import dataclass, field
from itertools import groupby
from pathlib import Path

import duckdb
import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from calibra.engine import bootstrap, catalog
from calibra.engine import workspace as ws
from calibra.engine.macros import Macro

VERSIONS_KEY = "calibra.metric_versions"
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


def _previous(folder: Path):
    path = folder / ws.EPISODE_METRICS_PARQUET
    if not path.exists():
        return None, {}
    return pl.read_parquet(path), ws.read_parquet_metadata(path, VERSIONS_KEY) or {}


def _run_pass(con, view: str, metrics: list[Macro], episodes: list[int] | None) -> pl.DataFrame:
    sql = catalog.render("analyzer_pass", view=view, metrics=metrics, filtered=episodes is not None)
    params = {"episodes": episodes} if episodes is not None else {}
    return pl.from_arrow(con.sql(sql, params=params).to_arrow_table())


def materialise(con: duckdb.DuckDBPyConnection, folder: Path, macros: dict[str, Macro],
                on_step=None) -> Materialisation:
    """Bring ``episode_metrics.parquet`` and ``dataset_metrics.parquet`` up to date."""
    report = Materialisation()
    current = pl.from_arrow(pq.read_table(folder / ws.EPISODES_PARQUET, columns=["episode_index", "source_key"]))
    current = current.rename({"source_key": SOURCE_KEY})
    previous, versions = _previous(folder)

    if previous is not None:
        unchanged = current.join(previous.select("episode_index", SOURCE_KEY), on=["episode_index", SOURCE_KEY])
        kept_ids = set(unchanged["episode_index"].to_list())
        report.dropped_episodes = previous.height - previous.join(current, on="episode_index").height
    else:
        kept_ids = set()
    dirty = sorted(set(current["episode_index"].to_list()) - kept_ids)
    report.reused_episodes = len(kept_ids)
    report.computed_episodes = len(dirty)

    result = current
    # One pass per input view: every analyzer's metrics over the same frames share one scan.
    key = lambda m: m.view  # noqa: E731
    for view, group in groupby(sorted(macros.values(), key=key), key=key):
        group = list(group)
        stale = [m for m in group
                 if previous is None or versions.get(m.name) != m.version or m.name not in previous.columns]
        fresh = [m for m in group if m not in stale]
        report.recomputed_columns += [m.name for m in stale]
        report.reused_columns += [m.name for m in fresh]
        if stale:
            if on_step:
                on_step(f"{view}: computing {', '.join(m.name for m in stale)} for every episode")
            result = result.join(_run_pass(con, view, stale, None), on="episode_index", how="left")
            report.passes += 1
        if fresh:
            old = previous.filter(pl.col("episode_index").is_in(list(kept_ids))).select(
                "episode_index", *[m.name for m in fresh])
            if dirty:
                if on_step:
                    on_step(f"{view}: computing {len(dirty)} new or changed episodes")
                new = _run_pass(con, view, fresh, dirty)
                old = pl.concat([old, new.cast(old.schema)], how="vertical_relaxed")
                report.passes += 1
            result = result.join(old, on="episode_index", how="left")

    changed = bool(report.recomputed_columns or dirty or report.dropped_episodes or previous is None)
    if changed:
        table = result.sort("episode_index").to_arrow()
        ws.write_parquet(folder / ws.EPISODE_METRICS_PARQUET, table,
                         {VERSIONS_KEY: {m.name: m.version for m in macros.values()}})
    if changed or not (folder / ws.DATASET_METRICS_PARQUET).exists():
        write_dataset_metrics(folder, result, macros)
    return report


def write_dataset_metrics(folder: Path, metrics: pl.DataFrame, macros: dict[str, Macro]) -> None:
    rows = {"metric": [], "mean": [], "ci_low": [], "ci_high": [], "n_episodes": [], "version": []}
    for m in macros.values():
        values = metrics[m.name].cast(pl.Float64).to_numpy() if m.name in metrics.columns else np.array([])
        values = values[np.isfinite(values)]
        mean, low, high = bootstrap.mean_interval(values)
        for k, v in zip(rows, (m.name, mean, low, high, int(values.size), m.version), strict=True):
            rows[k].append(v)
    table = pa.table({
        "metric": pa.array(rows["metric"], pa.string()),
        "mean": pa.array(rows["mean"], pa.float64()),
        "ci_low": pa.array(rows["ci_low"], pa.float64()),
        "ci_high": pa.array(rows["ci_high"], pa.float64()),
        "n_episodes": pa.array(rows["n_episodes"], pa.int64()),
        "version": pa.array(rows["version"], pa.int32()),
    })
    ws.write_parquet(folder / ws.DATASET_METRICS_PARQUET, table)
