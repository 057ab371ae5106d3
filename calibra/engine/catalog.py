"""The catalog: a DuckDB database with every view of sql/ and every macro of macros/ defined.

The same ``calibra.duckdb`` file serves the CLI, notebooks and the duckdb shell. Views are jinja2
templates over the landed files; the database is built under a temporary name and renamed.
"""

from __future__ import annotations

import glob
import hashlib
import os
from pathlib import Path

import duckdb

from calibra import sqlfiles
from calibra.confidence import CONFIDENCE
from calibra.engine import kernels
from calibra.engine import workspace as ws
from calibra.engine.macros import Macro, _Sources, calibra_sources
from calibra.lazy import pa, pq
from calibra.metrics.frames import DEFAULT_JERK_SIGMA
from calibra.resources import data_dir

# Views over the landing, in dependency order (DuckDB binds a view when it is created).
LANDING_VIEWS = ("steps", "step_intervals", "episodes", "findings")
# The dataset constants (a table the materialiser fills) and the views that read them.
CONSTANT_VIEWS = ("stats_check",)
# Views over the shipped registry, the same for every dataset.
REGISTRY_VIEWS = ("references", "claims")
# Views over the materialised tables, created once they exist.
METRIC_VIEWS = ("episode_metrics", "episode_features", "dataset_metrics", "near_duplicates", "episode_neighbours",
                "timing", "dataset_level", "episode_scores", "outliers", "flags")


render = sqlfiles.render

# Beyond this many files the steps view reads them through a glob that matches exactly those
# files: DuckDB holds about 7 KB for each file a view names (140 MB at 20,000 files, measured on
# the benchmark's 10 M frames), a glob almost nothing. Fewer files are named one by one, so that
# a file a recorder is still writing beside them is never read.
GLOB_BEYOND_FILES = 2000


def files_glob(files: list[str]) -> str | None:
    """A glob pattern whose matches are exactly ``files`` (all at one depth under their common
    folder, all .parquet), where there are more than GLOB_BEYOND_FILES of them; else None."""
    if len(files) <= GLOB_BEYOND_FILES or not all(f.endswith(".parquet") for f in files):
        return None
    root = Path(os.path.commonpath(files))
    depths = {len(Path(f).relative_to(root).parts) for f in files}
    if len(depths) != 1:
        return None
    pattern = str(root.joinpath(*["*"] * (depths.pop() - 1), "*.parquet"))
    return pattern if sorted(glob.glob(pattern)) == sorted(files) else None


def view_context(folder: Path, info: dict) -> dict:
    return {
        "folder": folder,
        "files": info["steps"]["files"],
        "files_glob": None,  # the files named one by one (define_landing's steps view may glob them)
        "columns": info["steps"]["columns"],
        "extra_columns": info["steps"]["extra_columns"],
        "union_by_name": "true" if info["steps"].get("union_by_name", True) else "false",
        "period": 1.0 / float(info["fps"]),
        "rates_differ": bool(info.get("rates_differ")),
        "gripper_dims": "[" + ", ".join(str(d + 1) for d in info.get("gripper_dims", [])) + "]",  # 1-based
        "jerk_sigma": float(info["options"].get("sigma_limit") or DEFAULT_JERK_SIGMA),
        "action_dim": int(info.get("action_dim") or 0),
        "state_dim": int(info.get("state_dim") or 0),
        "declared_stats": (info.get("declared") or {}).get("stats") or {},
        "episode_columns": pq.read_schema(folder / ws.EPISODES_PARQUET).names,
    }


def registry_context(folder: Path) -> dict:
    """The reference-profile and claim files the registry views read (the user's as of now)."""
    home = folder.parents[1]  # <home>/datasets/<name>
    user = sorted(str(p) for p in (home / "references").glob("*.json"))
    return {
        "reference_files": sorted(str(p) for p in data_dir("references").glob("*.json")) + user,
        "claim_files": sorted(str(p) for p in data_dir("claims").glob("*.json")),
        "confidence": CONFIDENCE,
    }


# The code that derives the catalog's own results from the frames and the metrics (the pairs
# step, the control mode read into dataset.json): an edit to it, or to a calibra module it uses,
# makes what the last build stored stale, as a metric's edit makes its column stale.
DERIVED_BY = ("pairs.py", "control_mode.py")


def signature(macros: dict[str, Macro]) -> str:
    """Changes whenever a view template, a metric's definition or the code deriving the catalog's
    own results changes: the database must be rebuilt (and the materialiser then recomputes what
    the change touched)."""
    h = hashlib.sha256()
    for path in sorted(data_dir("sql").rglob("*.sql")):
        h.update(path.read_bytes())
    for m in macros.values():
        h.update(f"{m.name}:{m.key}".encode())
    sources = _Sources()  # the two share most of their modules: each read and parsed once (3.5 ms)
    derived = {p: None for name in DERIVED_BY for p in calibra_sources(Path(__file__).with_name(name), sources=sources)}
    for path in derived:
        h.update(sources.text(path).encode())
    return h.hexdigest()[:16]


def macro_rows(macros: dict[str, Macro]) -> pa.Table:
    ms = list(macros.values())
    return pa.table({
        "name": [m.name for m in ms],
        "version": pa.array([m.version for m in ms], pa.int32()),
        "analyzer": [m.analyzer for m in ms],
        "unit": [m.unit for m in ms],
        "better": [m.better for m in ms],
        "needs": [f"{m.view}({', '.join(m.args)})" for m in ms],
        "description": [m.description for m in ms],
        "citation": [m.citation for m in ms],
        "negligible": pa.array([m.negligible for m in ms], pa.float64()),
        "relative": [m.relative for m in ms],
        "language": ["python" if m.is_python else "sql" for m in ms],
        "definition": [f"{m.path.parent.name}/{m.path.name}" for m in ms],
        "code_hash": [m.code_hash for m in ms],
    })


def define_landing(con: duckdb.DuckDBPyConnection, folder: Path, info: dict, macros: dict[str, Macro]) -> None:
    """Create the landing views, load every macro and the metrics_catalog table."""
    context = {**view_context(folder, info), "files_glob": files_glob(info["steps"]["files"])}
    for view in LANDING_VIEWS:
        con.execute(render(view, **context))
    for macro in macros.values():
        if not macro.is_python:  # a SQL macro; a Python metric runs on the frames, not in SQL
            con.execute(macro.body)
    con.register("macro_rows", macro_rows(macros))
    con.execute(render("metrics_catalog"))
    con.unregister("macro_rows")


def define_constants(con: duckdb.DuckDBPyConnection, folder: Path, info: dict, constants: dict) -> None:
    """The dataset_constants table (one row: rate, grippers, jerk sigma, every action and state
    dimension's range, mean and std, from the materialiser) and the views that read it."""
    vector = pa.list_(pa.float64())
    row = pa.table({
        "fps": pa.array([constants["fps"]], pa.float64()),
        "gripper_dims": pa.array([constants["gripper_dims"]], pa.list_(pa.int32())),
        "jerk_sigma": pa.array([constants["jerk_sigma"]], pa.float64()),
        **{f"{role}_{k}": pa.array([constants[f"{role}_{k}"]], vector)
           for k in ("low", "high") for role in ("action", "state")},
        **{f"{role}_{k}": pa.array([constants[f"{role}_{k}"]], vector)
           for role in ("action", "state") for k in ("mean", "std")},
    })
    con.register("constants_row", row)
    con.execute("CREATE OR REPLACE TABLE dataset_constants AS SELECT * FROM constants_row")
    con.unregister("constants_row")
    context = view_context(folder, info)
    for view in CONSTANT_VIEWS:
        con.execute(render(view, **context))


def define_metric_views(con: duckdb.DuckDBPyConnection, folder: Path, info: dict,
                        macros: dict[str, Macro]) -> None:
    context = view_context(folder, info)
    context["features"] = [m.name for m in macros.values() if m.table == "episode_features"]
    context["hidden"] = kernels.MOMENT_COLUMNS
    context["metrics"] = list(macros)  # views that read a metric's column only where it is loaded
    for view in METRIC_VIEWS:
        con.execute(render(view, **context))
    if (folder / ws.CORESET_PARQUET).exists():  # the last calibra prune's result
        con.execute(render("coreset", folder=folder))
    registry = registry_context(folder)
    if registry["reference_files"] and registry["claim_files"]:
        for view in REGISTRY_VIEWS:
            con.execute(render(view, **registry))
    runs = history_runs(folder)
    if runs is not None:  # audit_runs, metric_history, check_results: `calibra run`'s history
        con.execute(render("history", runs=str(runs)))
    recorded = outcomes_folder(folder)
    if recorded is not None:  # calibra predict --record-outcome
        con.execute(render("outcomes", folder=str(recorded)))


def outcomes_folder(folder: Path) -> Path | None:
    """The workspace's folder of measured outcomes, where it holds one or more."""
    recorded = folder.parents[1] / ws.OUTCOMES_DIR
    return recorded if recorded.is_dir() and any(recorded.glob("*.parquet")) else None


def history_runs(folder: Path) -> Path | None:
    """The workspace's folder of recorded runs (calibra run), where it holds one or more."""
    runs = folder.parents[1] / ws.HISTORY_DIR / "runs"
    return runs if runs.is_dir() and any(p.is_dir() for p in runs.iterdir()) else None


def build_temporary(folder: Path) -> tuple[duckdb.DuckDBPyConnection, Path]:
    """A connection to a new database under a temporary name beside ``calibra.duckdb``."""
    tmp = ws.temp_path_beside(folder / ws.CATALOG_DB)
    return prepare(duckdb.connect(str(tmp))), tmp


def discard_temporary(tmp: Path) -> None:
    """Remove a temporary database that will not be published, with its WAL and spill folder."""
    import shutil

    tmp.unlink(missing_ok=True)
    Path(str(tmp) + ".wal").unlink(missing_ok=True)
    shutil.rmtree(str(tmp) + ".tmp", ignore_errors=True)


def publish(con: duckdb.DuckDBPyConnection, tmp: Path, folder: Path) -> None:
    """Close the temporary database and move it into place as ``calibra.duckdb``."""
    con.close()
    os.replace(tmp, folder / ws.CATALOG_DB)
    Path(str(tmp) + ".wal").unlink(missing_ok=True)


def prepare(con: duckdb.DuckDBPyConnection) -> duckdb.DuckDBPyConnection:
    con.execute("SET enable_progress_bar = false")  # the CLI shows its own progress, on a TTY only
    return con


def connect(folder: Path, read_only: bool = False) -> duckdb.DuckDBPyConnection:
    return prepare(duckdb.connect(str(folder / ws.CATALOG_DB), read_only=read_only))
