"""How many of a generated dataset's planted defects the flags name (the demo's scorecard)."""

from __future__ import annotations

import json
from pathlib import Path

from calibra.engine import catalog
from calibra.lazy import pa
from calibra.reports.query import fetch_rows

MANIFEST = "calibra_defects.json"


def planted_recall(con, dataset_root: Path) -> list[dict]:
    """One row per defect kind: planted episodes, flagged episodes, the metrics that flagged them."""
    path = Path(dataset_root) / MANIFEST
    if not path.exists():
        return []
    manifest = json.loads(path.read_text())
    rows = [(int(ep), kind) for ep, entry in manifest.items() for kind in entry["defects"]]
    planted = pa.table({"episode_index": pa.array([r[0] for r in rows], pa.int64()),
                        "kind": pa.array([r[1] for r in rows], pa.string())})
    con.register("planted", planted)
    try:
        return fetch_rows(con, catalog.render("reports/planted_defects"))
    finally:
        con.unregister("planted")
