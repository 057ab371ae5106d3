"""calibra query DATASET SQL: ad-hoc SQL over the views."""

import csv
import io
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.lazy import pa
from calibra.reports.query import run_sql_all, run_user_sql

FORMATS = ("table", "csv", "json", "parquet")


def _cell(value) -> str:
    return "NULL" if value is None else str(value)


def _write(table: "pa.Table", fmt: str, out: Path | None) -> None:
    if fmt == "parquet":
        if out is None:
            raise typer.BadParameter("parquet output needs --out FILE", param_hint="--format")
        ws.write_parquet(out, table)
        return
    if fmt == "json":
        text = common.to_json(table.to_pylist()) + "\n"
    elif fmt == "csv":
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(table.column_names)
        for row in table.to_pylist():
            writer.writerow(["" if v is None else v for v in row.values()])
        text = buf.getvalue()
    else:
        grid = Table(*table.column_names, show_lines=False)
        for row in table.to_pylist():
            grid.add_row(*(_cell(v) for v in row.values()))
        if out is None and sys.stdout.isatty():  # a terminal: its own width
            common.out.print(grid)
            common.err.print(f"[dim]{table.num_rows} row(s)[/]")
            return
        text = _full_width(grid)
    if out is None:
        sys.stdout.write(text)
    else:
        tmp = ws.temp_path_beside(out)
        tmp.write_text(text)
        tmp.replace(out)


def _full_width(grid: Table) -> str:
    """The table at the width its cells need, for a file or a pipe (whose width is unknown, and
    where rich would squeeze every column into 80 characters)."""
    from rich.console import Console

    width = Console(width=10**6).measure(grid).maximum
    buf = io.StringIO()
    Console(file=buf, width=width, color_system=None).print(grid)
    return buf.getvalue()


@common.handle_errors
@common.dataset_options(format_flag="--source-format")
def query(
    dataset: Annotated[str | None, typer.Argument(help="A dataset (folder or Hub ID); with --all, the SQL.")] = None,
    sql: Annotated[str | None, typer.Argument(help="The SQL; '-' reads it from stdin.")] = None,
    all_datasets: Annotated[bool, typer.Option("--all", help="Run over every landed dataset.")] = False,
    fmt: Annotated[str, typer.Option("--format", "-f", help="table, csv, json or parquet.")] = "table",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Write to FILE instead of stdout.")] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", "-p", help="Bind $name: -p name=value (repeatable).")] = None,
    allow_writes: Annotated[bool, typer.Option(
        "--allow-writes", help="Let the SQL read and write any file (COPY … TO, read_csv of other files).")] = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Run SQL over a dataset's views: steps, episodes, episode_metrics, dataset_metrics,
    flags, outliers, findings, timing, metrics_catalog. The SQL is read-only: it reads the
    dataset's own files and writes none (--allow-writes lifts that).

    Example: calibra query ./my_dataset "SELECT episode_index, jitter_cv FROM episode_metrics
    ORDER BY 2 DESC LIMIT 5" --format json
    """
    if fmt not in FORMATS:
        raise typer.BadParameter(f"'{fmt}' is not one of {', '.join(FORMATS)}", param_hint="--format")
    if all_datasets:
        sql, dataset = sql or dataset, None
    if sql is None:
        raise typer.BadParameter("give the dataset and the SQL (or --all and the SQL)", param_hint="SQL")
    if sql == "-":
        sql = sys.stdin.read()
    params = {}
    for item in param or []:
        name, sep, value = item.partition("=")
        if not sep:
            raise typer.BadParameter(f"'{item}' is not name=value", param_hint="--param")
        params[name] = value
    if all_datasets:
        table = run_sql_all(src.workspace, sql, params, allow_writes)
    else:
        with common.opened(dataset, src) as ds:
            table = run_user_sql(ds.con, ds.workspace, ds.info, sql, params, allow_writes)
    _write(table, fmt, out)
