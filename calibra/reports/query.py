"""Ad-hoc SQL over a dataset's catalog, or over every landed dataset at once.

A user's SQL reads what the views read and nothing else: the connection is read-only, may open
only the dataset's own folders (workspace, source, shipped references) and cannot change that;
COPY and EXPORT, the statements that write files, are refused unless writes are allowed.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import duckdb

from calibra.engine import catalog
from calibra.engine import workspace as ws
from calibra.errors import QueryError
from calibra.lazy import pa
from calibra.resources import data_dir

WRITING_STATEMENTS = {duckdb.StatementType.COPY, duckdb.StatementType.EXPORT}


def _fetch(con: duckdb.DuckDBPyConnection, sql: str, params: dict | None, fetch: Callable):
    """``fetch(relation)`` of ``sql``'s result; None for a statement without one (SET); DuckDB's
    message, as a QueryError, on error (raised as the query runs, which may be in ``fetch``)."""
    try:
        rel = con.sql(sql, params=params or None)
        return fetch(rel) if rel is not None else None
    except duckdb.Error as exc:
        raise QueryError(str(exc).strip()) from None


def run_sql(con: duckdb.DuckDBPyConnection, sql: str, params: dict | None = None) -> pa.Table:
    """Run ``sql`` (with ``$name`` parameters) and return its rows; DuckDB's message on error."""
    table = _fetch(con, sql, params, lambda rel: rel.to_arrow_table())
    return table if table is not None else pa.table({})


def fetch_rows(con: duckdb.DuckDBPyConnection, sql: str, params: dict | None = None) -> list[dict]:
    """``run_sql``'s rows as dicts, fetched by DuckDB itself: for reports that convert no array
    (nor import pyarrow to do so)."""
    rows = _fetch(con, sql, params, lambda rel: [dict(zip(rel.columns, r, strict=True)) for r in rel.fetchall()])
    return rows or []


@contextmanager
def rows_table(con: duckdb.DuckDBPyConnection, name: str, rows: list[dict]):
    """``rows`` (dicts with the same keys) as the temporary table ``name`` while the block runs,
    typed by DuckDB from the values (no Arrow table: warm reports import no pyarrow)."""
    con.execute(f"CREATE OR REPLACE TEMP TABLE {name} AS SELECT unnest($rows, recursive := true)", {"rows": rows})
    try:
        yield
    finally:
        con.execute(f"DROP TABLE IF EXISTS temp.{name}")


def readable_folders(folder: Path, info: dict) -> list[str]:
    """Every folder the views of a dataset read: its workspace folder, the source, the folders of
    its step files, the shipped and the user's reference profiles and claims."""
    home = folder.parents[1]
    places = {folder, Path(info["root"]), home / "references", home / ws.HISTORY_DIR, home / ws.OUTCOMES_DIR,
              data_dir("references"), data_dir("claims")}
    places.update(Path(f).parent for f in info["steps"]["files"])
    return sorted(str(p.resolve()).rstrip("/") + "/" for p in places)


def sandbox(con: duckdb.DuckDBPyConnection, folder: Path, info: dict) -> None:
    """Let ``con`` read only the dataset's own folders, for good: nothing else on disk or the
    network, and no setting can be changed back."""
    if con.execute("SELECT current_setting('lock_configuration')").fetchall()[0][0]:
        return  # sandboxed already (and for good)
    folders = ", ".join("'" + f.replace("'", "''") + "'" for f in readable_folders(folder, info))
    catalog.prepare(con)
    con.execute(f"SET allowed_directories = [{folders}]")
    con.execute("SET enable_external_access = false")
    con.execute("SET lock_configuration = true")


def check_read_only(sql: str, allow_writes: bool) -> None:
    """Refuse COPY … TO and EXPORT DATABASE unless writes are allowed."""
    if allow_writes:
        return
    try:
        kinds = {s.type for s in duckdb.extract_statements(sql)}
    except duckdb.Error as exc:
        raise QueryError(str(exc).strip()) from None
    explained = [s.query for s in duckdb.extract_statements(sql) if s.type == duckdb.StatementType.EXPLAIN]
    for text in explained:  # EXPLAIN ANALYZE runs the statement it explains
        inner = re.sub(r"^\s*EXPLAIN\s+(ANALYZE\s+)?", "", text, flags=re.IGNORECASE)
        try:
            kinds |= {s.type for s in duckdb.extract_statements(inner)}
        except duckdb.Error:
            pass
    if kinds & WRITING_STATEMENTS:
        raise QueryError("calibra query is read-only: COPY and EXPORT write files (use --format csv/json/parquet "
                         "--out FILE, or pass --allow-writes)")


def run_user_sql(con: duckdb.DuckDBPyConnection, folder: Path, info: dict, sql: str, params: dict | None = None,
                 allow_writes: bool = False) -> pa.Table:
    """A user's SQL on a dataset's catalog: sandboxed unless ``allow_writes``."""
    check_read_only(sql, allow_writes)
    if not allow_writes:
        sandbox(con, folder, info)
    return run_sql(con, sql, params)


def run_sql_all(workspace, sql: str, params: dict | None = None, allow_writes: bool = False) -> pa.Table:
    """Run a user's ``sql`` on every landed dataset; the rows gain a leading ``dataset`` column."""
    tables = []
    for folder in ws.landed_folders(ws.home(workspace)):
        info = json.loads((folder / ws.DATASET_JSON).read_text())
        con = catalog.connect(Path(folder), read_only=True)
        try:
            t = run_user_sql(con, Path(folder), info, sql, params, allow_writes)
        finally:
            con.close()
        tables.append(t.add_column(0, "dataset", pa.array([folder.name] * t.num_rows, pa.string())))
    if not tables:
        raise QueryError(f"no dataset is landed in {ws.home(workspace)}; run `calibra land SOURCE` first")
    return pa.concat_tables(tables, promote_options="permissive")
