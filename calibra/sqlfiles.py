"""The SQL of sql/: jinja2 templates, rendered with a few filters for identifiers and literals."""

import math
from pathlib import Path

import jinja2

from calibra.resources import data_dir


def ident(name: str) -> str:
    """A quoted SQL identifier."""
    return '"' + str(name).replace('"', '""') + '"'


def literal(text) -> str:
    """A quoted SQL string literal."""
    return "'" + str(text).replace("'", "''") + "'"


def number(value) -> str:
    """A DOUBLE literal: NaN and infinities (a dataset's stats of data holding NaN) spelled as DuckDB reads them."""
    value = float(value)
    return repr(value) if math.isfinite(value) else f"'{value}'::DOUBLE"


def sql_list(items) -> str:
    return "[" + ", ".join(literal(i) for i in items) + "]"


def path_literal(folder, name: str) -> str:
    return literal(Path(folder) / name)


_env = jinja2.Environment(
    loader=jinja2.FileSystemLoader(str(data_dir("sql"))),
    undefined=jinja2.StrictUndefined,
    keep_trailing_newline=True,
)
_env.filters.update(ident=ident, sql_list=sql_list, path_literal=path_literal, literal=literal, number=number)


def render(name: str, **context) -> str:
    """The SQL of ``sql/<name>.sql`` rendered with ``context``."""
    return _env.get_template(f"{name}.sql").render(**context)
