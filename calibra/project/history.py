"""The history tables of `calibra run`: append-only Parquet in the workspace, one folder per run
(``history/runs/<run_id>/``) holding its audit_runs, metric_history and check_results rows. A run
is built under a temporary name and renamed into place: recorded whole or not at all, and two
runs at once are two folders."""

from __future__ import annotations

import os
import secrets
import shutil
import time
from pathlib import Path

import duckdb

from calibra import sqlfiles
from calibra.engine import workspace as ws
from calibra.lazy import pa

TABLES = ("audit_runs", "metric_history", "check_results")
SCHEMAS = {
    "audit_runs": pa.schema([
        ("run_id", pa.string()), ("started_at", pa.timestamp("us", tz="UTC")),
        ("finished_at", pa.timestamp("us", tz="UTC")), ("project", pa.string()), ("dataset", pa.string()),
        ("source", pa.string()), ("fingerprint", pa.string()), ("calibra_version", pa.string()),
        ("macro_keys", pa.string()), ("n_episodes", pa.int64()), ("n_frames", pa.int64()),
        ("score", pa.float64()), ("verdict", pa.string()), ("computed_episodes", pa.int64()),
        ("recomputed_columns", pa.int64()), ("episode_ids", pa.list_(pa.int64())),
        ("critical_flags", pa.list_(pa.string())),
    ]),
    "metric_history": pa.schema([
        ("run_id", pa.string()), ("dataset", pa.string()), ("metric", pa.string()), ("mean", pa.float64()),
        ("ci_low", pa.float64()), ("ci_high", pa.float64()), ("p90", pa.float64()), ("n_episodes", pa.int64()),
        ("version", pa.int64()), ("macro_key", pa.string()),
    ]),
    "check_results": pa.schema([
        ("run_id", pa.string()), ("dataset", pa.string()), ("check", pa.string()), ("kind", pa.string()),
        ("severity", pa.string()), ("status", pa.string()), ("message", pa.string()), ("value", pa.float64()),
        ("threshold", pa.float64()), ("failing_rows", pa.int64()), ("sample", pa.string()),
    ]),
}
# What each table holds, for the generated docs.
DESCRIPTIONS = {
    "audit_runs": "one row per run and dataset: when, the source's fingerprint, calibra's and every macro's "
                  "version, episodes and frames, score, verdict, what was recomputed, episode ids, critical flags",
    "metric_history": "one row per run, dataset and metric: mean, 95% interval, 90th percentile, the macro's "
                      "version and key (version:code hash)",
    "check_results": "one row per run, dataset and check: kind, severity, pass / fail / skipped / error, the "
                     "message, value and threshold, how many rows failed and a sample of them (JSON)",
}


def runs_folder(home: Path) -> Path:
    return Path(home) / ws.HISTORY_DIR / "runs"


def new_run_id() -> str:
    """Sortable by time, unique across runs started at once."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + secrets.token_hex(3)


def record(home: Path, run_id: str, rows: dict[str, list[dict]]) -> Path:
    """Write one run's rows of every table, whole or not at all; return its folder."""
    final = runs_folder(home) / run_id
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = ws.temp_folder(final.parent.parent, f".run-{run_id}.")
    try:
        for name in TABLES:
            ws.write_parquet(tmp / f"{name}.parquet", pa.Table.from_pylist(rows.get(name, []), schema=SCHEMAS[name]))
        os.replace(tmp, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def has_runs(home: Path) -> bool:
    folder = runs_folder(home)
    return folder.is_dir() and any(p.is_dir() for p in folder.iterdir())


def connect(home: Path) -> duckdb.DuckDBPyConnection:
    """An in-memory connection with the history views (there must be at least one run)."""
    con = duckdb.connect()
    con.execute("SET enable_progress_bar = false")
    con.execute(sqlfiles.render("history", runs=str(runs_folder(home))))
    return con
