"""The SQL endpoint's guard: one SELECT, on a connection that can neither write nor read a file
that is not a landed table, bounded in rows and bytes, interrupted after a time limit.

Three walls, each enough on its own for what it covers: the statement must be a single SELECT
(no COPY, ATTACH, INSTALL, SET, CREATE); the dataset's database is opened read-only; and the
connection is sandboxed for good (external access off, only the dataset's folders readable,
configuration locked), so a table function such as read_csv('/etc/passwd') is refused by DuckDB.
"""

import threading
import time

import duckdb
import pyarrow as pa

from calibra.errors import QueryError

ALLOWED = {duckdb.StatementType.SELECT}  # not EXPLAIN: EXPLAIN ANALYZE runs the statement it explains
MEMORY_LIMIT = "1GB"  # per dataset database (and for the in-memory one): a query cannot take the machine
BATCH_ROWS = 64  # rows fetched at a time, so an oversized result stops at the first batch past the cap
MAX_SQL_CHARS = 20_000
MAX_ROWS = 10_000
MAX_BYTES = 8 << 20  # of the result in Arrow memory; JSON is about the same or smaller
TIME_LIMIT_S = 10.0


def check_statement(sql: str) -> None:
    """Refuse anything but one SELECT."""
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
    con.execute(f"SET memory_limit = '{MEMORY_LIMIT}'")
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
    started = time.monotonic()
    try:
        rel = con.sql(sql)
        if rel is None:
            return pa.table({}), False
        reader = rel.limit(max_rows + 1).to_arrow_reader(BATCH_ROWS)
        batches, size = [], 0
        for batch in reader:
            size += batch.nbytes
            if size > MAX_BYTES:
                raise QueryError(f"the result is over {MAX_BYTES / 1e6:.0f} MB, the most that is sent: select fewer "
                                 "columns or rows (steps.action lists are large)")
            if time.monotonic() - started > time_limit_s:
                raise duckdb.InterruptException("time limit")
            batches.append(batch)
        table = pa.Table.from_batches(batches, schema=reader.schema)
    except duckdb.InterruptException:
        raise QueryError(f"the query ran past the time limit of {time_limit_s:g} s and was stopped") from None
    except (duckdb.Error, pa.ArrowException, OSError) as exc:  # the Arrow reader reports DuckDB's errors as its own
        if "INTERRUPT" in str(exc):
            raise QueryError(f"the query ran past the time limit of {time_limit_s:g} s and was stopped") from None
        raise QueryError(str(exc).strip()) from None
    finally:
        timer.cancel()
    truncated = table.num_rows > max_rows
    return table.slice(0, max_rows), truncated
