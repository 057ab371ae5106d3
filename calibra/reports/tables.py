"""The reports' data tables: CSV files under sql/ (score curves, certify rules, remedies), read
with DuckDB so their types are inferred the same way everywhere."""

import duckdb

from calibra.resources import data_dir


def read_csv(name: str) -> list[dict]:
    """Rows of ``sql/<name>`` as dicts."""
    path = data_dir("sql") / name
    return duckdb.sql(f"SELECT * FROM read_csv('{path}', header = true)").to_arrow_table().to_pylist()
