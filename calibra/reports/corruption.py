"""Every metric of two audits side by side: original and corrupted, the change, and whether it
exceeds the original's bootstrap interval (the reaction table of `calibra corrupt`)."""

from calibra import sqlfiles
from calibra.engine import workspace as ws
from calibra.reports.query import run_sql


def reaction(original, corrupted) -> list[dict]:
    """Rows of sql/reports/corruption_reaction.sql, the corrupted catalog attached to the original's."""
    con = original.con
    con.execute(f"ATTACH {sqlfiles.literal(corrupted.workspace / ws.CATALOG_DB)} AS corrupted (READ_ONLY)")
    try:
        return run_sql(con, sqlfiles.render("reports/corruption_reaction")).to_pylist()
    finally:
        con.execute("DETACH corrupted")
