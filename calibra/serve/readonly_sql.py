"""The SQL endpoint's guard: one SELECT, on a connection that can neither write nor read a file
that is not a landed table, bounded in rows and bytes, interrupted after a time limit.

Three walls, each enough on its own for what it covers: the statement must be a single SELECT
(no COPY, ATTACH, INSTALL, SET, CREATE); the dataset's database is opened read-only; and the
connection is sandboxed for good (external access off, only the dataset's folders readable,
configuration locked), so a table function such as read_csv('/etc/passwd') is refused by DuckDB.
And each query runs in a worker process of its own with its address space capped and a deadline,
because DuckDB builds some results (a list per row, say) before any limit of its own applies.
"""

from __future__ import annotations

import sys
import threading
import time

import duckdb

from calibra.errors import QueryError
from calibra.lazy import pa

ALLOWED = {duckdb.StatementType.SELECT}  # not EXPLAIN: EXPLAIN ANALYZE runs the statement it explains
MEMORY_LIMIT = "1GB"  # per dataset database (and for the in-memory one): a query cannot take the machine
BATCH_ROWS = 64  # rows fetched at a time, so an oversized result stops at the first batch past the cap
MAX_SQL_CHARS = 20_000
MAX_ROWS = 10_000
MAX_BYTES = 8 << 20  # of the result in Arrow memory; JSON is about the same or smaller
TIME_LIMIT_S = 10.0
WORKER_MEMORY_BYTES = 2 << 30  # a query's whole process: over it, DuckDB fails to allocate and says so
GRACE_S = 3.0  # past the time limit, the worker is killed if DuckDB's own interrupt did not stop it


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


def sandboxed(database: str | None, folder, info: dict | None) -> duckdb.DuckDBPyConnection:
    """A dataset's catalog opened read-only, memory-capped and sandboxed to its folders; the
    locked in-memory database when ``database`` is None. Where the database is already sandboxed
    in this process (DuckDB shares one per file), its settings are locked, and already these."""
    if database is None:
        return sandbox_memory(duckdb.connect(":memory:"))
    from pathlib import Path

    from calibra.reports.query import sandbox

    con = duckdb.connect(database, read_only=True)
    if not con.execute("SELECT current_setting('lock_configuration')").fetchall()[0][0]:
        con.execute(f"SET memory_limit = '{MEMORY_LIMIT}'")
    sandbox(con, Path(folder), info)
    return con


def run_bounded(con: duckdb.DuckDBPyConnection, sql: str, max_rows: int = MAX_ROWS,
                time_limit_s: float = TIME_LIMIT_S) -> tuple[pa.Table, bool]:
    """The rows of a checked ``sql`` on ``con`` (at most ``max_rows``; whether more there were),
    interrupted after ``time_limit_s``."""
    check_statement(sql)
    late = f"the query ran past the time limit of {time_limit_s:g} s and was stopped"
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
        raise QueryError(late) from None
    except duckdb.OutOfMemoryException:
        raise QueryError("the query needs more memory than a query may use: select fewer or smaller rows") from None
    except (duckdb.Error, pa.ArrowException, OSError) as exc:  # the Arrow reader reports DuckDB's errors as its own
        if "INTERRUPT" in str(exc):
            raise QueryError(late) from None
        raise QueryError(str(exc).strip()) from None
    finally:
        timer.cancel()
    truncated = table.num_rows > max_rows
    return table.slice(0, max_rows), truncated


def _worker(send, database: str | None, folder: str | None, info: dict | None, sql: str, max_rows: int,
            time_limit_s: float) -> None:
    """One query in a process of its own: capped, connected, sandboxed, run; the rows sent back as
    Arrow IPC, or the error as text."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (WORKER_MEMORY_BYTES, WORKER_MEMORY_BYTES))
    try:
        con = sandboxed(database, folder, info)
        table, truncated = run_bounded(con, sql, max_rows, time_limit_s)
        sink = pa.BufferOutputStream()
        with pa.ipc.new_stream(sink, table.schema) as writer:
            writer.write_table(table)
        send.send(("ok", sink.getvalue().to_pybytes(), truncated))
    except QueryError as exc:  # run_bounded's: a DuckDB error, the time limit, out of memory, the byte cap
        send.send(("error", str(exc), False))
    except Exception as exc:  # noqa: BLE001 - whatever it was, the caller gets one line
        send.send(("error", f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc) else ''}", False))


_CONTEXT = None


def _isolatable() -> bool:
    """Whether a worker can start: multiprocessing re-imports the main module in it, which a script
    read from stdin does not have (a server started that way queries in its own process)."""
    import os

    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None):
        return True
    path = getattr(main, "__file__", None)
    return path is None or os.path.isfile(path)


def _in_process(database, folder, info, sql, max_rows, time_limit_s) -> tuple[pa.Table, bool]:
    con = sandboxed(database, folder, info)
    try:
        return run_bounded(con, sql, max_rows, time_limit_s)
    finally:
        con.close()


def _context():
    global _CONTEXT
    if _CONTEXT is None:
        import multiprocessing

        # forkserver: workers fork from a clean process that imported DuckDB once, never from the
        # server's own (its threads and DuckDB's make fork unsafe), and start in milliseconds.
        _CONTEXT = multiprocessing.get_context("forkserver")
        _CONTEXT.set_forkserver_preload(["duckdb", "pyarrow", "calibra.serve.readonly_sql"])
    return _CONTEXT


def run_isolated(database: str | None, folder: str | None, info: dict | None, sql: str,
                 max_rows: int = MAX_ROWS, time_limit_s: float = TIME_LIMIT_S) -> tuple[pa.Table, bool]:
    """``run_bounded`` in a worker process (see the module's note): on ``database``, a dataset's
    catalog opened read-only and sandboxed to ``folder``, or on an in-memory database when None."""
    check_statement(sql)  # refused here already: no process for a statement that cannot run
    if not _isolatable():
        return _in_process(database, folder, info, sql, max_rows, time_limit_s)
    ctx = _context()
    receive, send = ctx.Pipe(duplex=False)
    worker = ctx.Process(target=_worker, args=(send, database, folder, info, sql, max_rows, time_limit_s),
                         daemon=True)
    worker.start()
    send.close()
    try:
        if not receive.poll(time_limit_s + GRACE_S):
            raise QueryError(f"the query ran past the time limit of {time_limit_s:g} s and was stopped")
        try:
            kind, payload, truncated = receive.recv()
        except EOFError:  # the worker died without a word
            raise QueryError("the query's worker process ended without an answer (out of memory, or it could not "
                             "start: the server's log says which)") from None
    finally:
        if worker.is_alive():
            worker.kill()
        worker.join(5)
        receive.close()
    if kind == "error":
        raise QueryError(payload)
    return pa.ipc.open_stream(payload).read_all(), truncated
