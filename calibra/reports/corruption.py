"""Every metric of two audits side by side: original and corrupted, the change, and whether it
exceeds the original's bootstrap interval (the reaction table of `calibra corrupt`)."""

from calibra.reports.side_by_side import side_by_side


def reaction(original, corrupted) -> list[dict]:
    """Rows of sql/reports/corruption_reaction.sql, the corrupted catalog attached to the original's."""
    return side_by_side(original, corrupted, "corrupted", "reports/corruption_reaction")
