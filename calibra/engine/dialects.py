"""The SQL metrics for a warehouse: the step_intervals view and every SQL macro as a per-episode
query, transpiled from DuckDB with sqlglot.

Warehouses have no ``CREATE MACRO``, so a macro is inlined: its body is parsed, its parameters
replaced by the call's arguments, and calls to other macros of the same file inlined in turn.
Where sqlglot does not carry a DuckDB construct into the target, calibra's own rewrite does (a
list average becomes an ``aggregate`` over the list); a construct neither carries is reported as
not exportable for that dialect, with the reason, and never emitted.
"""

import re
from dataclasses import dataclass

import sqlglot
from sqlglot import exp
from sqlglot.errors import ErrorLevel, SqlglotError

from calibra.engine.macros import Macro
from calibra.errors import BadInput

_DEFINITION = re.compile(r"CREATE\s+OR\s+REPLACE\s+MACRO\s+(\w+)\s*\(([^)]*)\)\s+AS\s+(.*?);", re.S | re.I)
# What the warehouse's steps table holds: the frames' clock, one row per frame.
STEPS_COLUMNS = ("episode_index", "frame_index", "timestamp", "camera_timestamps")
# Dialects whose lambdas calibra's list rewrite targets (Spark's higher-order functions).
HIGHER_ORDER = {"spark", "spark2", "databricks"}
# Dialects with an exact median aggregate: elsewhere sqlglot writes a function that does not exist
# (Trino's is approximate, BigQuery's is analytic only), so median_dt_s is not exportable there.
EXACT_MEDIAN = {"duckdb", "spark", "spark2", "databricks", "snowflake", "postgres", "redshift"}
# Checked against DuckDB's values by the test suite (tests/integration/test_sql_export_spark.py).
TESTED = {"duckdb", "spark"}


@dataclass
class Exported:
    name: str  # the metric, or "step_intervals" for the view
    sql: str | None  # None where it could not be exported
    why: str | None = None  # why not


def definitions(macro: Macro) -> dict[str, tuple[list[str], exp.Expression]]:
    """name -> (parameters, body) for every CREATE MACRO of a SQL metric's file."""
    found = {}
    for name, params, body in _DEFINITION.findall(_without_comments(macro.body)):
        found[name] = ([p.strip() for p in params.split(",") if p.strip()], sqlglot.parse_one(body, read="duckdb"))
    if macro.name not in found:
        raise BadInput(macro.path, f"defines no macro named {macro.name}")
    return found


def _without_comments(sql: str) -> str:
    return "\n".join(line.split("--")[0] for line in sql.splitlines())


def inline(name: str, args: list[exp.Expression], macros: dict) -> exp.Expression:
    """The body of macro ``name`` with its parameters replaced by ``args``, macros it calls inlined."""
    params, body = macros[name]
    by_param = dict(zip(params, args, strict=True))

    def substitute(node):
        if isinstance(node, exp.Column) and not node.table and node.name in by_param:
            return by_param[node.name].copy()
        if isinstance(node, exp.Anonymous) and node.name.lower() in macros:
            return exp.paren(inline(node.name.lower(), [a.copy() for a in node.expressions], macros), copy=False)
        return node

    return body.copy().transform(substitute)


def _list_average(node):
    """DuckDB's list_avg(x) as Spark's higher-order aggregate: sum / size, NULL for an empty or NULL list."""
    if isinstance(node, exp.Anonymous) and node.name.lower() == "list_avg":
        (values,) = node.expressions
        total = sqlglot.parse_one("AGGREGATE(x, CAST(0 AS DOUBLE), (acc, v) -> acc + v)", read="spark")
        total = total.transform(lambda n: values.copy() if isinstance(n, exp.Column) and n.name == "x" else n)
        size = exp.func("size", values.copy())
        return exp.Case(ifs=[exp.If(this=exp.GT(this=size, expression=exp.Literal.number(0)),
                                    true=exp.Div(this=total, expression=size.copy()))])
    return node


def _leftover_duckdb(tree: exp.Expression) -> str | None:
    """A DuckDB list function sqlglot passed through untranslated (the target has no such function)."""
    for node in tree.find_all(exp.Anonymous):
        if node.name.lower().startswith("list_"):
            return node.name.lower()
    return None


def transpile(tree: exp.Expression, dialect: str) -> str:
    if dialect in HIGHER_ORDER:
        tree = tree.transform(_list_average)
    leftover = _leftover_duckdb(tree)
    if leftover and dialect != "duckdb":
        raise SqlglotError(f"{leftover}() has no equivalent in {dialect} that calibra knows")
    if tree.find(exp.Median) and dialect not in EXACT_MEDIAN:
        raise SqlglotError(f"{dialect} has no exact median aggregate")
    return tree.sql(dialect=dialect, unsupported_level=ErrorLevel.RAISE, pretty=True)


def metric_query(macro: Macro, dialect: str) -> Exported:
    """One SQL metric as SELECT episode_index, <metric> FROM step_intervals GROUP BY episode_index."""
    if macro.view != "step_intervals":
        return Exported(macro.name, None, f"reads the {macro.view} view, which is not exported")
    try:
        body = inline(macro.name, [exp.column(a) for a in macro.args], definitions(macro))
        tree = exp.select("episode_index", exp.alias_(body, macro.name)).from_("step_intervals").group_by(
            "episode_index")
        return Exported(macro.name, transpile(tree, dialect))
    except SqlglotError as e:
        return Exported(macro.name, None, str(e).splitlines()[0])


def step_intervals(dialect: str, fps: float | None) -> Exported:
    """The per-frame clock the SQL metrics aggregate, over a table ``steps`` (STEPS_COLUMNS, plus
    ``fps`` where no rate is given): dt since the previous frame of the episode, and the period."""
    # A float64 literal (Spark reads 1.0 / 30.0 as a decimal of six places: 1e-4 s off in 300 frames).
    period = f"{1.0 / float(fps)!r}" if fps else "CAST(1 AS DOUBLE) / fps"
    sql = ("SELECT episode_index, frame_index, timestamp, camera_timestamps, "
           "timestamp - lag(timestamp) OVER (PARTITION BY episode_index ORDER BY frame_index) AS dt, "
           f"CAST({period} AS DOUBLE) AS period FROM steps")
    tree = sqlglot.parse_one(sql, read="duckdb")
    return Exported("step_intervals", f"CREATE OR REPLACE VIEW step_intervals AS\n{transpile(tree, dialect)}")


def export(macros: dict[str, Macro], dialect: str, fps: float | None = None) -> list[Exported]:
    """The view, then every SQL metric, in ``dialect`` (a name sqlglot knows)."""
    try:
        if not dialect.strip():
            raise ValueError
        sqlglot.Dialect.get_or_raise(dialect)
    except ValueError:
        raise BadInput(dialect, f"is not a dialect sqlglot knows ({', '.join(sorted(_dialects()))})") from None
    sql_metrics = [m for m in macros.values() if not m.is_python]
    return [step_intervals(dialect, fps), *(metric_query(m, dialect) for m in sql_metrics)]


def _dialects() -> list[str]:
    return [d.value for d in sqlglot.Dialects if d.value]
