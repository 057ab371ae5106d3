"""`calibra history`: a dataset's recorded runs read back as one series per metric, oldest first,
with the runs where a metric's definition changed marked (a jump there is not drift)."""

import re
from datetime import datetime, timedelta, timezone
from pathlib import Path

from calibra.engine import catalog
from calibra.errors import BadInput, UnknownDataset
from calibra.project import history
from calibra.reports.query import fetch_rows

SPARKS = "▁▂▃▄▅▆▇█"
_SINCE = re.compile(r"^(?P<n>\d+)(?P<unit>[hdw])$")
UNITS = {"h": "hours", "d": "days", "w": "weeks"}


def parse_since(text: str | None) -> datetime:
    """'30d', '12h', '2w' or an ISO date -> the earliest time to show (default: all)."""
    if not text:
        return datetime(1970, 1, 1, tzinfo=timezone.utc)
    m = _SINCE.match(text)
    if m:
        return datetime.now(timezone.utc) - timedelta(**{UNITS[m.group("unit")]: int(m.group("n"))})
    try:
        when = datetime.fromisoformat(text)
    except ValueError:
        raise BadInput(text, "--since is a span (30d, 12h, 2w) or a date (2026-12-01)") from None
    return when if when.tzinfo else when.replace(tzinfo=timezone.utc)


def sparkline(values: list[float | None]) -> str:
    shown = [v for v in values if v is not None]
    if not shown:
        return ""
    low, high = min(shown), max(shown)
    span = high - low
    return "".join(" " if v is None else SPARKS[0 if span == 0 else min(7, int((v - low) / span * 8))]
                   for v in values)


def trend(home: Path, dataset: str, metric: str | None = None, since: str | None = None,
          project: str | None = None) -> dict:
    """The runs of ``dataset`` (a project's dataset name, or its source path) and every metric's series."""
    if not history.has_runs(home):
        raise UnknownDataset(f"no run is recorded in {home}: run `calibra run` first")
    con = history.connect(home)
    try:
        # audit_runs read once (every run's file), without the per-episode lists nothing here needs
        con.execute("CREATE TEMP TABLE runs AS SELECT * EXCLUDE (episode_ids, critical_flags, macro_keys) "
                    "FROM audit_runs")
        names = {r[0]: r[1] for r in con.execute("SELECT DISTINCT dataset, source FROM runs").fetchall()}
        resolved = str(Path(dataset).resolve()) if Path(dataset).exists() else None
        name = dataset if dataset in names else next((n for n, s in names.items() if s == resolved), None)
        if name is None:
            raise UnknownDataset(f"{dataset}: no recorded run of it (recorded: {', '.join(sorted(names))})")
        params = {"dataset": name, "project": project, "since": parse_since(since), "metric": metric}
        rows = fetch_rows(con, catalog.render("project/trend", runs="runs"), params)
        runs = fetch_rows(con, "SELECT run_id, started_at, score, verdict, n_episodes, computed_episodes FROM runs "
                            "WHERE dataset = $d AND started_at >= $since ORDER BY started_at, run_id",
                       {"d": name, "since": parse_since(since)})
    finally:
        con.close()
    if metric and not rows:
        raise UnknownDataset(f"{metric}: not a metric recorded for {name}")
    series: dict[str, list[dict]] = {}
    for r in rows:
        series.setdefault(r["metric"], []).append(
            {"run_id": r["run_id"], "started_at": r["started_at"].isoformat(), "mean": r["mean"],
             "ci_low": r["ci_low"], "ci_high": r["ci_high"], "redefined": r["redefined"]})
    metrics = []
    for name_, points in series.items():
        values = [p["mean"] for p in points]
        known = [v for v in values if v is not None]
        metrics.append({"metric": name_, "runs": len(points), "first": known[0] if known else None,
                        "last": known[-1] if known else None, "sparkline": sparkline(values),
                        "redefined_at": [p["run_id"] for p in points if p["redefined"]], "points": points})
    return {"dataset": name, "source": names[name], "runs": [{**r, "started_at": r["started_at"].isoformat()}
                                                             for r in runs], "metrics": metrics}
