"""The audit as one self-contained HTML page: the report's tables plus SVG plots — each metric's
distribution over episodes, a per-episode strip of how far each episode stands out, and the
action traces of the most flagged episodes. Geometry is computed here; the page is a template."""

from __future__ import annotations

import datetime
import math

import jinja2

from calibra import __version__
from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.lazy import np
from calibra.reports.certify import finding_remedies
from calibra.reports.profile import scalar_metrics
from calibra.reports.query import fetch_rows, run_sql

HIST_W, HIST_H = 240, 70
STRIP_CELL_H, STRIP_W, STRIP_MAX_COLUMNS = 9, 740, 300
TRACE_W, TRACE_H, TRACE_POINTS, TRACE_EPISODES = 920, 120, 400, 3
HISTORY_W, HISTORY_H = 240, 48  # one metric's line over the recorded runs
Z_FLAG = 3.5  # the outliers view's modified-z threshold
PALETTE = ("#4263eb", "#0ca678", "#f08c00", "#e64980", "#7048e8", "#1098ad", "#74b816", "#f03e3e")

_env = jinja2.Environment(loader=jinja2.PackageLoader("calibra.reports", "templates"),
                          autoescape=jinja2.select_autoescape(["html", "j2"]), undefined=jinja2.StrictUndefined)


def _finite(values) -> np.ndarray:
    a = np.asarray([v for v in values if v is not None], dtype=float)
    return a[np.isfinite(a)]


def histogram(values, mean) -> dict | None:
    a = _finite(values)
    if a.size < 2:
        return None
    lo, hi = float(a.min()), float(a.max())
    if hi - lo < 1e-12:
        lo, hi = lo - 0.5, hi + 0.5
    counts, edges = np.histogram(a, bins=min(24, max(6, a.size // 3)), range=(lo, hi))
    top = counts.max()
    width = HIST_W / len(counts)
    bars = [{"x": i * width, "w": max(width - 1, 1), "h": HIST_H * c / top, "y": HIST_H - HIST_H * c / top,
             "label": f"{edges[i]:.3g} – {edges[i + 1]:.3g}: {c}"} for i, c in enumerate(counts) if c]
    mean_x = None if mean is None or not math.isfinite(mean) else HIST_W * (mean - lo) / (hi - lo)
    return {"bars": bars, "mean_x": mean_x, "lo": f"{lo:.3g}", "hi": f"{hi:.3g}", "w": HIST_W, "h": HIST_H}


def _colour(z: float) -> str:
    """Grey within 1, then towards orange, red at the flag threshold and beyond."""
    t = min(max((z - 1.0) / (Z_FLAG - 1.0), 0.0), 1.0)
    grey, red = (241, 243, 245), (201, 42, 42)
    return "#" + "".join(f"{round(g + (r - g) * t):02x}" for g, r in zip(grey, red, strict=True))


def strip(cat: Catalog, metrics: list[dict]) -> dict:
    """Each episode's modified z per metric, worse direction positive, as the episode_scores
    view (the one the outliers view filters) gives it."""
    columns = scalar_metrics(cat)
    episodes = run_sql(cat.con, "SELECT episode_index FROM episode_metrics ORDER BY 1")["episode_index"].to_numpy()
    scores = fetch_rows(cat.con, catalog.render("reports/strip_scores"))
    worse = {(s["metric"], s["episode_index"]): s["worse_z"] for s in scores}
    better = {m["metric"]: m["better"] for m in metrics}
    rows = [m for m in columns if m in better and better[m] in ("lower", "higher")]
    groups = np.array_split(np.arange(len(episodes)), min(len(episodes), STRIP_MAX_COLUMNS))
    cell_w = STRIP_W / max(len(groups), 1)
    cells = []
    for r, metric in enumerate(rows):
        z = np.array([worse.get((metric, int(ep))) or 0.0 for ep in episodes])
        for c, group in enumerate(groups):
            worst = float(z[group].max()) if len(group) else 0.0
            first, last = int(episodes[group[0]]), int(episodes[group[-1]])
            label = f"{metric}, episode {first}" if first == last else f"{metric}, episodes {first}–{last}"
            cells.append({"x": c * cell_w, "y": r * STRIP_CELL_H, "w": cell_w + 0.2, "colour": _colour(worst),
                          "label": f"{label}: modified z {worst:+.1f}", "metric": metric, "z": worst,
                          "episodes": [int(episodes[i]) for i in group]})
    return {"cells": cells, "rows": [{"name": m, "y": i * STRIP_CELL_H} for i, m in enumerate(rows)],
            "w": STRIP_W, "h": STRIP_CELL_H * len(rows), "n_episodes": len(episodes),
            "grouped": len(groups) < len(episodes)}


def traces(cat: Catalog) -> list[dict]:
    worst = fetch_rows(cat.con, catalog.render("reports/worst_episodes"), {"limit": TRACE_EPISODES})
    out = []
    for w in worst:
        sql = catalog.render("reports/episode_actions")
        row = fetch_rows(cat.con, sql, {"episode": w["episode_index"]})[0]
        actions = np.array([a if a is not None else [] for a in row["actions"] or []], dtype=float)
        if actions.ndim != 2 or len(actions) < 2:
            continue
        keep = np.unique(np.linspace(0, len(actions) - 1, min(TRACE_POINTS, len(actions))).astype(int))
        lines = []
        for d in range(actions.shape[1]):
            y = actions[keep, d]
            lo, hi = np.nanmin(y), np.nanmax(y)
            scale = (hi - lo) or 1.0
            xs = TRACE_W * keep / (len(actions) - 1)
            ys = TRACE_H - 4 - (TRACE_H - 8) * (np.nan_to_num(y, nan=lo) - lo) / scale
            lines.append({"points": " ".join(f"{x:.1f},{v:.1f}" for x, v in zip(xs, ys, strict=True)),
                          "colour": PALETTE[d % len(PALETTE)], "label": f"action[{d}]: {lo:.3g} to {hi:.3g}"})
        out.append({"episode_index": w["episode_index"], "flags": w["metrics"], "n_frames": len(actions),
                    "lines": lines, "w": TRACE_W, "h": TRACE_H})
    return out


def history(cat: Catalog) -> list[dict]:
    """Each metric's mean over the recorded runs of this dataset (calibra run), as a small line;
    the runs where its definition changed marked. Empty without a history."""
    has = cat.con.execute("SELECT count(*) FROM duckdb_views() WHERE view_name = 'metric_history'").fetchall()[0][0]
    if not has:
        return []
    rows = fetch_rows(cat.con, catalog.render("reports/history_trend"), {"source": cat.info["source"]})
    series: dict[str, list[dict]] = {}
    for r in rows:
        series.setdefault(r["metric"], []).append(r)
    out = []
    for metric, points in series.items():
        values = [p["mean"] for p in points]
        known = [v for v in values if v is not None and np.isfinite(v)]
        if len(points) < 2 or not known:
            continue
        low, high = min(known), max(known)
        span = (high - low) or 1.0
        xy = [(6 + i * (HISTORY_W - 12) / (len(points) - 1), HISTORY_H - 6 - ((v - low) / span) * (HISTORY_H - 12))
              if v is not None and np.isfinite(v) else None for i, v in enumerate(values)]
        out.append({"metric": metric, "w": HISTORY_W, "h": HISTORY_H, "runs": len(points),
                    "first": known[0], "last": known[-1],
                    "points": " ".join(f"{x:.1f},{y:.1f}" for x, y in (p for p in xy if p is not None)),
                    "redefined": [{"x": xy[i][0], "y": xy[i][1], "run": p["run_id"]}
                                  for i, p in enumerate(points) if p["redefined"] and xy[i] is not None]})
    return out


def render_html(cat: Catalog, report: dict) -> str:
    """The audit report (``calibra.reports.audit.audit``'s dict) as a self-contained HTML page."""
    values = run_sql(cat.con, "SELECT * FROM episode_metrics").to_pydict()
    distributions = []
    for m in report["metrics"]:
        h = histogram(values.get(m["metric"], []), m["mean"]) if m["metric"] in values else None
        if h:
            distributions.append({"metric": m, "plot": h})
    return _env.get_template("audit.html.j2").render(
        report=report, remedies=finding_remedies(), distributions=distributions,
        strip=strip(cat, report["metrics"]), traces=traces(cat), history=history(cat),
        version=__version__, generated=datetime.datetime.now().strftime("%Y-%m-%d %H:%M"))
