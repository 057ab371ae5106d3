"""The audit report: dataset summary, clock behaviour, metric means with intervals, findings and
the episodes that stand out. Every part is a query over the catalog."""

import math

from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.errors import BadInput
from calibra.policies import POLICY_CHUNKS
from calibra.reports.query import fetch_rows

OUTLIER_LIMIT = 25


def check_policy(policy: str | None) -> str | None:
    """``policy`` if it is a policy family calibra knows (or None); else BadInput."""
    if policy is not None and policy not in POLICY_CHUNKS:
        raise BadInput(policy, f"is not a policy family ({', '.join(POLICY_CHUNKS)})")
    return policy


def _rows(cat: Catalog, report_sql: str, **params) -> list[dict]:
    return fetch_rows(cat.con, catalog.render(f"reports/{report_sql}"), params)


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def episode_rates(con) -> dict:
    """The lowest and highest rate of an episode (the same where the dataset has one rate)."""
    low, high = con.execute("SELECT min(fps), max(fps) FROM episodes").fetchall()[0]
    return {"min": low, "max": high}


def summary(cat: Catalog) -> dict:
    info = cat.info
    return {
        "name": cat.folder.name,
        "source": info["source"],
        "workspace": str(cat.folder),
        "format": info["format"],
        "format_version": info["format_version"],
        "revision": info.get("revision"),
        "robot": info.get("robot"),
        "fps": None if info.get("rates_differ") else info["fps"],  # no one rate where the episodes differ
        "episode_fps": episode_rates(cat.con),
        "n_episodes": info["n_episodes"],
        "n_frames": info["n_frames"],
        "action_key": info["action_key"],
        "state_key": info["state_key"],
        "action_dim": info.get("action_dim"),
        "state_dim": info.get("state_dim"),
        "key_notes": info.get("key_notes", []),
        "image_columns": info.get("image_columns", []),
        "image_bytes_read": 0,  # image columns are never part of a metric query (see tests)
        "declared": info.get("declared", {}),
    }


def audit(cat: Catalog, outlier_limit: int = OUTLIER_LIMIT, policy: str | None = None) -> dict:
    """The full audit of a dataset as plain data (what ``calibra audit --json`` prints).

    Args:
        cat: an open catalog (``calibra.engine.open.open_catalog``).
        outlier_limit: how many outlier rows to return at most.
        policy: a key of POLICY_CHUNKS: also list the episodes shorter than its action chunk.

    Returns:
        A dict with ``dataset``, ``timing``, ``metrics``, ``findings``, ``outliers``,
        ``materialisation``.
    """
    timing = fetch_rows(cat.con, "SELECT * FROM timing")[0]
    dataset_level = fetch_rows(cat.con, "SELECT * FROM dataset_level")[0]
    short = None
    if policy:
        chunk = POLICY_CHUNKS[policy]
        rows = _rows(cat, "short_for_policy", chunk=chunk)
        short = {"policy": policy, "chunk": chunk, "episodes": rows}
    metrics = _rows(cat, "audit_metrics")
    outliers = _rows(cat, "audit_outliers", limit=outlier_limit)
    n_outliers = fetch_rows(cat.con, "SELECT count(*) AS n FROM outliers WHERE is_worse")[0]["n"]
    return {
        "dataset": summary(cat),
        "timing": {k: _clean(v) for k, v in timing.items()},
        "dataset_level": {k: _clean(v) for k, v in dataset_level.items()},
        "short_for_policy": short,
        "metrics": [{k: _clean(v) for k, v in m.items()} for m in metrics],
        "findings": _rows(cat, "audit_findings"),
        "outliers": [{k: _clean(v) for k, v in o.items()} for o in outliers],
        "n_flagged_outliers": n_outliers,
        "materialisation": cat.materialisation.as_dict(),
    }
