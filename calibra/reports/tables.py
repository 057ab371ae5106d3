"""The reports' data tables: CSV files under sql/ (score curves, certify rules, remedies), read
with DuckDB so their types are inferred the same way everywhere."""

import copy
import functools

import duckdb

from calibra.reports.query import fetch_rows
from calibra.resources import data_dir


@functools.cache
def _rows(name: str) -> tuple[dict, ...]:
    # A connection of its own: DuckDB's default one refuses a second thread's call (calibra serve).
    with duckdb.connect() as con:
        path = data_dir("sql") / name
        return tuple(fetch_rows(con, f"SELECT * FROM read_csv('{path}', header = true)"))


def read_csv(name: str) -> list[dict]:
    """Rows of ``sql/<name>`` as dicts (the caller's own copies: the files are read once)."""
    return copy.deepcopy(list(_rows(name)))
