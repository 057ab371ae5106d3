"""calibra sql --dialect spark: the SQL metrics and their clock view, for a warehouse."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common


@common.handle_errors
def sql(
    dialect: Annotated[str, typer.Option("--dialect", help="A dialect sqlglot knows: spark, trino, bigquery, "
                                                           "snowflake, postgres, duckdb, ...")] = "spark",
    fps: Annotated[float | None, typer.Option(
        "--fps", min=0.001, help="The control rate the clock view declares (default: a column fps of steps).")] = None,
    metric: Annotated[list[str] | None, typer.Option("--metric", help="Only this SQL metric (repeatable).")] = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Write the SQL to this file.")] = None,
    json_out: common.JsonFlag = False,
) -> None:
    """Print the step_intervals view and every SQL metric as a per-episode query in another SQL
    dialect, transpiled from DuckDB with sqlglot (macros inlined; calibra's own rewrites where
    sqlglot does not carry a construct). The view reads a table steps(episode_index, frame_index,
    timestamp, camera_timestamps). A metric that cannot be carried over is listed as not
    exportable, with the reason, never emitted broken. Spark's output is tested against DuckDB's
    values on local pyspark; other dialects are transpiled by sqlglot and untested.

    Example: calibra sql --dialect spark --fps 30 --out calibra_metrics.sql
    """
    from calibra.engine import macros as registry
    from calibra.engine import workspace as ws
    from calibra.engine.dialects import TESTED, export
    from calibra.errors import BadInput

    found = registry.scan()
    sql_metrics = [n for n, m in found.items() if not m.is_python]
    unknown = [m for m in metric or [] if m not in sql_metrics]
    if unknown:
        raise BadInput(unknown[0], f"is not a SQL metric ({', '.join(sql_metrics)}; the others are Python)")
    exported = [e for e in export(found, dialect, fps) if not metric or e.name in metric or e.name == "step_intervals"]
    if out is not None and out.is_dir():
        raise BadInput(out, "is a folder: --out names the file to write")
    if json_out:
        document = {"dialect": dialect, "tested_against_duckdb": dialect in TESTED,
                    "statements": [vars(e) for e in exported]}
        if out:
            ws.write_text(out, common.to_json(document) + "\n")
        common.print_json(document)
        return
    header = [f"-- calibra's SQL metrics for {dialect}, transpiled from DuckDB by sqlglot"
              + ("" if dialect in TESTED else " (not tested against DuckDB's values)"),
              "-- each metric is one row per episode over the step_intervals view", ""]
    parts = [f"-- {e.name}\n{e.sql};\n" if e.sql else f"-- {e.name}: not exportable to {dialect}: {e.why}\n"
             for e in exported]
    text = "\n".join(header) + "\n".join(parts)
    if out:
        ws.write_text(out, text)
        done = sum(1 for e in exported if e.sql)
        common.out.print(f"wrote {done} of {len(exported)} statements to {out}", highlight=False)
    else:
        common.print_line(text.rstrip("\n"))
