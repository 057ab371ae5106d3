"""Compare a dataset with a reference profile: per-metric yours / reference / delta, what it means
(only where a claim backs the reading), and which episodes to prune or what to investigate."""

from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.reports import claims as registry
from calibra.reports.profile import distribution
from calibra.reports.query import fetch_rows

PRUNE_LIMIT = 10
DATASET_LEVEL = ("near_duplicate_fraction", "short_episode_fraction")  # compared as dataset values


def _reading(mine: dict, ref: dict, better: str | None) -> str:
    """worse / better / similar against the reference's 10th-90th percentile band (or its mean)."""
    low, high = ref.get("p10"), ref.get("p90")
    value = mine["mean"]
    if low is None or high is None:
        low = high = ref.get("mean")
    slack = mine.get("negligible") or 0.0
    above, below = value > high + slack, value < low - slack
    if not (above or below):
        return "similar"
    if better == "lower":
        return "worse" if above else "better"
    if better == "higher":
        return "worse" if below else "better"
    return "different"


def _arrow(delta: float, scale: float) -> str:
    if abs(delta) <= 1e-12 or (scale and abs(delta) / scale < 1e-3):
        return "="
    return "▲" if delta > 0 else "▼"


def _backing(found: list[dict], metric: str, reference: dict, reading: str):
    for claim in registry.for_metric(found, metric, reference):
        text = claim["interpretation"].get(reading)
        if text:
            return claim, text
    return None, None


def _beyond(cat: Catalog, metric: str, edge: float, lower: bool) -> list[dict]:
    sql = catalog.render("reports/episodes_beyond", metric=metric, lower_is_better=lower)
    return fetch_rows(cat.con, sql, {"edge": edge, "limit": PRUNE_LIMIT})


def compare(cat: Catalog, reference: dict, claims: list[dict] | None = None) -> dict:
    """The comparison as plain data (what ``calibra compare --json`` prints)."""
    found = registry.load_all() if claims is None else claims
    mine = {r["metric"]: r for r in distribution(cat)}
    level = fetch_rows(cat.con, "SELECT * FROM dataset_level")[0]
    for name in DATASET_LEVEL:
        mine[name] = {"mean": level.get(name), "better": "lower", "negligible": 0.0}
    ref_metrics = dict(reference.get("metrics") or {})
    for name in DATASET_LEVEL:
        value = (reference.get("dataset_level") or {}).get(name)
        ref_metrics[name] = {"mean": value, "p10": value, "p90": value}
    rows, actions = [], []
    for metric in sorted(set(mine) & set(ref_metrics)):
        m, r = mine[metric], ref_metrics[metric]
        if m.get("mean") is None or r.get("mean") is None:
            continue
        delta = m["mean"] - r["mean"]
        reading = _reading(m, r, m.get("better"))
        claim, text = _backing(found, metric, reference, reading) if reading in ("worse", "better") else (None, None)
        rows.append({
            "metric": metric, "analyzer": m.get("analyzer"), "better": m.get("better"),
            "yours": m["mean"], "yours_ci": [m.get("ci_low"), m.get("ci_high")],
            "reference": r["mean"], "reference_band": [r.get("p10"), r.get("p90")],
            "delta": delta, "arrow": _arrow(delta, abs(r["mean"]) or abs(m["mean"])), "reading": reading,
            "interpretation": text,
            "claim": {"id": claim["id"], "confidence": registry.confidence(claim),
                      "contradicted_by": registry.summary(claim)["contradicted_by"]} if claim else None,
        })
        if reading != "worse":
            continue
        lower = m.get("better") == "lower"
        edge = r.get("p90") if lower else r.get("p10")
        episodes = _beyond(cat, metric, edge, lower) if metric not in DATASET_LEVEL and edge is not None else []
        if metric == "near_duplicate_fraction":
            actions.append({"kind": "prune", "metric": metric, "episodes": [],
                            "text": "Deduplicate: drop the later episode of each pair in the near_duplicates view"})
        elif claim and episodes:
            actions.append({"kind": "prune", "metric": metric, "episodes": [e["episode_index"] for e in episodes],
                            "text": f"Prune or re-record the episodes beyond the reference's "
                                    f"{'90th' if lower else '10th'} percentile of {metric} ({edge:.4g})"})
        else:
            actions.append({"kind": "investigate", "metric": metric,
                            "episodes": [e["episode_index"] for e in episodes],
                            "text": f"Investigate {metric}: worse than the reference"
                                    + ("" if claim else ", and no claim says what that means")})
    return {
        "dataset": cat.folder.name,
        "source": cat.info["source"],
        "reference": reference["name"],
        "reference_source": reference.get("source"),
        "metrics": rows,
        "actions": actions,
        "n_worse": sum(r["reading"] == "worse" for r in rows),
        "n_better": sum(r["reading"] == "better" for r in rows),
    }
