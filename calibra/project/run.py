"""`calibra run`: every dataset of a project landed and audited incrementally, every check run,
and the whole run appended to the history tables."""

import json
import math
from dataclasses import asdict
from datetime import datetime, timezone

from calibra import __version__
from calibra.dataset import Dataset, open_dataset
from calibra.engine import catalog
from calibra.engine import workspace as ws
from calibra.errors import BadInput, CalibraError, QueryError
from calibra.project import checks, history
from calibra.project.checks import Facts, Result
from calibra.project.config import DATASET_OPTIONS, DatasetSpec, Project
from calibra.reports import references
from calibra.reports.query import fetch_rows, run_user_sql

FAIL_ON = ("warn", "error")
# The project's dataset options that say how to read the source (the rest pick columns or metric settings).
SOURCE_OPTIONS = tuple(k for k in DATASET_OPTIONS if k not in ("action_key", "state_key", "gripper_dims",
                                                                "sigma_limit"))


def _now() -> datetime:
    return datetime.now(timezone.utc)


def _open(spec: DatasetSpec, home, on_step, engine=None) -> Dataset:
    o = spec.options
    return open_dataset(spec.source, home, o.get("action_key"), o.get("state_key"), on_step=on_step,
                        gripper_dims=o.get("gripper_dims"), sigma_limit=o.get("sigma_limit"),
                        source_options={k: o.get(k) for k in SOURCE_OPTIONS}, engine=engine)


def _previous(con, project: str, dataset: str) -> dict | None:
    if con is None:
        return None
    rows = fetch_rows(con, catalog.render("project/previous_run"), {"project": project, "dataset": dataset})
    if not rows:
        return None
    metrics = fetch_rows(con, "SELECT * FROM metric_history WHERE run_id = $run AND dataset = $dataset",
                      {"run": rows[0]["run_id"], "dataset": dataset})
    return {"run": rows[0], "metrics": {m["metric"]: m for m in metrics}}


def _facts(ds: Dataset, spec: DatasetSpec, home, previous: dict | None) -> Facts:
    reference = references.load(spec.reference, home) if spec.reference else None
    keys = ds.info.get("macro_keys") or {}
    metrics = {r["metric"]: {**r, "macro_key": keys.get(r["metric"])} for r in ds.distribution()}
    certificate = ds.certify(reference, spec.policy, spec.control_mode)
    flags = fetch_rows(ds.con, catalog.render("project/critical_flags"))
    return Facts(
        metrics=metrics,
        level=fetch_rows(ds.con, "SELECT * FROM dataset_level")[0],
        score=ds.score(reference, spec.control_mode)["score"],
        verdict=certificate["verdict"],
        certify_failures=certificate["failures"],
        reference=reference,
        critical_flags={f["key"]: f["message"] for f in flags},
        episode_ids=[r[0] for r in ds.con.execute("SELECT episode_index FROM episodes ORDER BY 1").fetchall()],
        previous=previous,
    )


def _failing_episodes(ds: Dataset):
    def failing(metric: str, op: str, threshold: float):
        sql = catalog.render("project/failing_episodes", metric=metric, op=op)
        rows = fetch_rows(ds.con, sql, {"threshold": threshold, "limit": 1_000_000})
        return rows[: checks.SAMPLE_ROWS], len(rows)

    return failing


def _sql_results(ds: Dataset, found: list[checks.SqlCheck]) -> list[Result]:
    """The project's SQL checks, last, on one read-only sandboxed connection (the sandbox locks
    the database's configuration for every connection to it in this process, so it comes after
    everything else this dataset needs)."""
    out = []
    if not found:
        return out
    con = catalog.connect(ds.workspace, read_only=True)
    try:
        results = []
        for check in found:
            try:
                results.append((check, run_user_sql(con, ds.workspace, ds.info, check.sql).to_pylist()))
            except QueryError as exc:
                results.append((check, exc))
    finally:
        con.close()
    for check, rows in results:
        if isinstance(rows, QueryError):
            out.append(Result(check.name, "sql", check.severity, "error", f"{check.path.name}: {rows}"))
            continue
        message = (f"{len(rows)} offending rows" if rows else "no offending row") + \
                  (f" ({check.description})" if check.description else "")
        out.append(Result(check.name, "sql", check.severity, "fail" if rows else "pass", message,
                          failing_rows=len(rows), sample=rows[: checks.SAMPLE_ROWS]))
    return out


def _check_all(ds: Dataset, project: Project, spec: DatasetSpec, facts: Facts, found) -> list[Result]:
    results = []
    failing = _failing_episodes(ds)
    for c in project.checks_for(spec):
        try:
            results.append(checks.metric_result(c, facts, failing) if c.kind == "metric"
                           else checks.change_result(c, facts))
        except (ValueError, CalibraError) as exc:  # a metric this dataset does not have, say
            results.append(Result(c.text, c.kind, c.severity, "error", str(exc)))
    return results + _sql_results(ds, [c for c in found if c.applies_to(spec.name)])


def failed(result: Result, fail_on: str) -> bool:
    """Whether a result fails the run: a failing or erroring check at ``fail_on`` or above."""
    return result.status in ("fail", "error") and (fail_on == "warn" or result.severity == "error")


def _json_safe(rows: list[dict]) -> str:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    return json.dumps([{k: clean(v) for k, v in r.items()} for r in rows], default=str)


def run(project: Project, select: list[str] | None = None, fail_on: str = "error", on_step=None,
        engine=None) -> dict:
    """Run the project (or the ``select``-ed datasets); record the run; return what it found."""
    if fail_on not in FAIL_ON:
        raise BadInput(fail_on, f"--fail-on is one of {', '.join(FAIL_ON)}")
    names = list(dict.fromkeys(select or project.datasets))  # a name given twice runs once
    unknown = [n for n in names if n not in project.datasets]
    if unknown:
        raise BadInput(project.path, f"--select {unknown[0]}: no such dataset ({', '.join(project.datasets)})")
    found = checks.sql_checks(project.sql_checks)
    for check in found:
        stray = [d for d in check.datasets if d not in project.datasets]
        if stray:
            raise BadInput(check.path, f"datasets: '{stray[0]}' is not a dataset of the project "
                                       f"({', '.join(project.datasets)})")
    home = ws.home(project.workspace)
    run_id, started = history.new_run_id(), _now()
    before = history.connect(home) if history.has_runs(home) else None
    datasets, rows = [], {name: [] for name in history.TABLES}
    try:
        for i, name in enumerate(names):
            spec = project.datasets[name]
            if on_step:
                on_step(f"{name}: landing and auditing", done=i, total=len(names))
            datasets.append(_run_one(project, spec, home, run_id, started, before, found, rows, on_step, engine))
    finally:
        if before is not None:
            before.close()
    history.record(home, run_id, rows)
    failures = [r for d in datasets for r in d["results"] if failed(r, fail_on)]
    return {"run_id": run_id, "project": project.name, "started_at": started.isoformat(), "fail_on": fail_on,
            "datasets": [{**d, "results": [asdict(r) for r in d["results"]]} for d in datasets],
            "failed_checks": len(failures), "ok": not failures, "history": str(history.runs_folder(home) / run_id)}


def _run_one(project, spec, home, run_id, started, before, found, rows, on_step, engine=None) -> dict:
    try:
        ds = _open(spec, home, on_step, engine)
    except CalibraError as exc:  # one dataset that cannot be read fails its run, not the others'
        result = Result("landing", "landing", "error", "error", str(exc))
        rows["check_results"].append({"run_id": run_id, "dataset": spec.name, **_result_row(result)})
        return {"name": spec.name, "source": spec.source, "results": [result], "score": None, "verdict": None,
                "computed_episodes": None, "reused_episodes": None, "recomputed_columns": []}
    with ds:
        facts = _facts(ds, spec, home, _previous(before, project.name, spec.name))
        results = _check_all(ds, project, spec, facts, found)
        m = ds.materialisation
        info = ds.info
    rows["audit_runs"].append({
        "run_id": run_id, "started_at": started, "finished_at": _now(), "project": project.name,
        "dataset": spec.name, "source": spec.source, "fingerprint": info.get("fingerprint"),
        "calibra_version": __version__, "macro_keys": json.dumps(info.get("macro_keys") or {}, sort_keys=True),
        "n_episodes": info["n_episodes"], "n_frames": info["n_frames"], "score": facts.score,
        "verdict": facts.verdict, "computed_episodes": m["computed_episodes"],
        "recomputed_columns": len(m["recomputed_columns"]), "episode_ids": facts.episode_ids,
        "critical_flags": sorted(facts.critical_flags),
    })
    for metric, r in facts.metrics.items():
        rows["metric_history"].append({
            "run_id": run_id, "dataset": spec.name, "metric": metric, "mean": r["mean"], "ci_low": r["ci_low"],
            "ci_high": r["ci_high"], "p90": r["p90"], "n_episodes": r["n_episodes"], "version": r["version"],
            "macro_key": r["macro_key"]})
    for result in results:
        rows["check_results"].append({"run_id": run_id, "dataset": spec.name, **_result_row(result)})
    return {"name": spec.name, "source": spec.source, "results": results, "score": facts.score,
            "verdict": facts.verdict, "computed_episodes": m["computed_episodes"],
            "reused_episodes": m["reused_episodes"], "recomputed_columns": m["recomputed_columns"]}


def _result_row(r: Result) -> dict:
    return {"check": r.check, "kind": r.kind, "severity": r.severity, "status": r.status, "message": r.message,
            "value": r.value, "threshold": r.threshold, "failing_rows": r.failing_rows,
            "sample": _json_safe(r.sample)}
