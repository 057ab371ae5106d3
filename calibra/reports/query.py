"""Ad-hoc SQL over a dataset's catalog, or over every landed dataset at once."""

from pathlib import Path

import duckdb
import pyarrow as pa

from calibra.engine import catalog
from calibra.engine import workspace as ws
from calibra.errors import QueryError


def run_sql(con: duckdb.DuckDBPyConnection, sql: str, params: dict | None = None) -> pa.Table:
    """Run ``sql`` (with ``$name`` parameters) and return its rows; DuckDB's message on error."""
    try:
        rel = con.sql(sql, params=params or None)
        if rel is None:  # a statement without a result, such as SET
            return pa.table({})
        return rel.to_arrow_table()
    except duckdb.Error as exc:
        raise QueryError(str(exc).strip()) from None


def run_sql_all(workspace, sql: str, params: dict | None = None) -> pa.Table:
    """Run ``sql`` on every landed dataset; the rows gain a leading ``dataset`` column."""
    tables = []
    for folder in ws.landed_folders(ws.home(workspace)):
        con = catalog.connect(Path(folder), read_only=True)
        try:
            t = run_sql(con, sql, params)
        finally:
            con.close()
        tables.append(t.add_column(0, "dataset", pa.array([folder.name] * t.num_rows, pa.string())))
    if not tables:
        raise QueryError(f"no dataset is landed in {ws.home(workspace)}; run `calibra land SOURCE` first")
    return pa.concat_tables(tables, promote_options="permissive")
