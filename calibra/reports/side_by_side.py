"""Reports over two audited datasets at once: the second one's catalog attached, read-only, to
the first one's connection under an alias the report's SQL names."""

from calibra import sqlfiles
from calibra.engine import workspace as ws
from calibra.reports.query import fetch_rows


def side_by_side(first, second, alias: str, report: str) -> list[dict]:
    """Rows of sql/<report>.sql run on ``first``'s catalog with ``second``'s attached as ``alias``."""
    con = first.con
    con.execute(f"ATTACH {sqlfiles.literal(second.workspace / ws.CATALOG_DB)} AS {alias} (READ_ONLY)")
    try:
        return fetch_rows(con, sqlfiles.render(report))
    finally:
        con.execute(f"DETACH {alias}")


def before_after(before, after) -> list[dict]:
    """Every metric before and after a transform, against the source's interval (sql/reports/before_after.sql)."""
    return side_by_side(before, after, "after", "reports/before_after")
