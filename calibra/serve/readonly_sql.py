"""The SQL endpoint's guard: one SELECT, on a connection that can neither write nor read a file
that is not a landed table, bounded in rows and bytes, interrupted after a time limit.

Three walls, each enough on its own for what it covers: the statement must be a single SELECT
(no COPY, ATTACH, INSTALL, SET, CREATE); the dataset's database is opened read-only; and the
connection is sandboxed for good (external access off, only the dataset's folders readable,
configuration locked), so a table function such as read_csv('/etc/passwd') is refused by DuckDB.
"""

import threading

import duckdb
import pyarrow as pa

from calibra.errors import QueryError

ALLOWED = {duckdb.StatementType.SELECT, duckdb.StatementType.EXPLAIN}
MAX_SQL_CHARS = 20_000
MAX_ROWS = 10_000
MAX_BYTES = 8 << 20  # of the result in Arrow memory; JSON is about the same or smaller
TIME_LIMIT_S = 10.0


def check_statement(sql: str) -> None:
    """Refuse anything but one SELECT (or EXPLAIN of one)."""
    if len(sql) > MAX_SQL_CHARS:
        raise QueryError(f"the query is {len(sql):,} characters; at most {MAX_SQL_CHARS:,} are accepted")
    try:
        statements = duckdb.extract_statements(sql)
    except duckdb.Error as exc:
        raise QueryError(str(exc).strip()) from None
    if len(statements) != 1:
        raise QueryError(f"send one statement, not {len(statements)}")
    if statements[0].type not in ALLOWED:
        raise QueryError(f"the SQL endpoint is read-only: {statements[0].type.name} statements are refused "
                         "(only SELECT)")


def sandbox_memory(con: duckdb.DuckDBPyConnection) -> duckdb.DuckDBPyConnection:
    """An in-memory connection for queries that read no dataset: no file, no network, locked."""
    con.execute("SET enable_external_access = false")
    con.execute("SET lock_configuration = true")
    return con


def run_bounded(con: duckdb.DuckDBPyConnection, sql: str, max_rows: int = MAX_ROWS,
                time_limit_s: float = TIME_LIMIT_S) -> tuple[pa.Table, bool]:
    """The rows of a checked ``sql`` on ``con`` (at most ``max_rows``; whether more there were),
    interrupted after ``time_limit_s``."""
    check_statement(sql)
    timer = threading.Timer(time_limit_s, con.interrupt)
    timer.start()
    try:
        rel = con.sql(sql)
        table = rel.limit(max_rows + 1).to_arrow_table() if rel is not None else pa.table({})
    except duckdb.InterruptException:
        raise QueryError(f"the query ran past the time limit of {time_limit_s:g} s and was stopped") from None
    except duckdb.Error as exc:
        raise QueryError(str(exc).strip()) from None
    finally:
        timer.cancel()
    truncated = table.num_rows > max_rows
    table = table.slice(0, max_rows)
    if table.nbytes > MAX_BYTES:
        raise QueryError(f"the result is {table.nbytes / 1e6:.1f} MB; at most {MAX_BYTES / 1e6:.0f} MB are sent: "
                         "select fewer columns or rows (steps.action lists are large)")
    return table, truncated
