"""The checks of a project: metric checks written as comparisons (`dropout_rate < 0.02`,
`p90(jerk_spike_rate) <= reference.p90`, `score >= 75`, `verdict != NOT_CERTIFIED`), SQL checks
(a query over the views returning the offending rows), and change checks against the dataset's
previous run. Every check yields one result: pass, fail, skipped (nothing to compare) or error."""

import math
import operator
import re
from dataclasses import dataclass, field
from pathlib import Path

from calibra.engine.macros import split_header
from calibra.errors import BadInput

OPERATORS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
             "!=": operator.ne}
STATISTICS = ("mean", "p10", "p50", "p90")  # of a metric over the dataset's episodes
REFERENCE_STATISTICS = ("mean", "ci_low", "ci_high", "p10", "p50", "p90")
VERDICTS = ("CERTIFIED", "PROVISIONALLY_CERTIFIED", "NOT_CERTIFIED")
# Subjects besides the metrics: the score, the verdict and the dataset_level view's numbers.
DATASET_LEVEL = ("n_episodes", "short_episode_fraction", "trajectory_diversity", "near_duplicate_fraction",
                 "near_duplicate_pairs", "failed_demo_fraction", "length_median")
CHANGE_CHECKS = {
    "metric_moved": "a metric's mean moved by more than its 95% interval (or its negligible difference) since the "
                    "dataset's previous run; a metric whose definition changed in between is reported, not failed",
    "new_critical_flags": "a critical flag the previous run did not have",
    "episodes_removed": "episodes the previous run had and this one has not",
}
SAMPLE_ROWS = 5  # failing rows kept with a result
_CHECK = re.compile(r"^\s*(?P<subject>[A-Za-z_][A-Za-z0-9_]*(\s*\(\s*[A-Za-z_][A-Za-z0-9_]*\s*\))?)\s*"
                    r"(?P<op><=|>=|==|!=|<|>)\s*(?P<rhs>\S.*?)\s*$")
_CALL = re.compile(r"^(?P<stat>[A-Za-z0-9_]+)\s*\(\s*(?P<metric>[A-Za-z_][A-Za-z0-9_]*)\s*\)$")


@dataclass(frozen=True)
class MetricCheck:
    """A parsed comparison: subject (a metric, with a statistic; score; verdict; a dataset_level
    column), operator, and a number, a reference statistic or a verdict."""

    subject: str
    statistic: str | None
    op: str
    number: float | None = None
    reference: str | None = None
    verdict: str | None = None


def parse_metric_check(text: str, metrics=None) -> MetricCheck:
    """Parse ``text``; ``metrics`` (names) checks that a metric subject exists. ValueError says why."""
    m = _CHECK.match(text)
    if not m:
        raise ValueError(f"'{text}' is not a comparison such as `dropout_rate < 0.02` ({', '.join(OPERATORS)})")
    subject, op, rhs = m.group("subject").replace(" ", ""), m.group("op"), m.group("rhs").strip().strip("'\"")
    statistic = None
    call = _CALL.match(subject)
    if call:
        statistic, subject = call.group("stat"), call.group("metric")
        if statistic not in STATISTICS:
            raise ValueError(f"'{statistic}' is not a statistic ({', '.join(STATISTICS)})")
    if subject == "verdict":
        word = rhs.upper().replace(" ", "_")
        if word not in VERDICTS or op not in ("==", "!="):
            raise ValueError(f"a verdict check is `verdict == X` or `verdict != X`, X one of {', '.join(VERDICTS)}")
        return MetricCheck("verdict", None, op, verdict=word)
    is_metric = subject not in ("score",) and subject not in DATASET_LEVEL
    if statistic is not None and not is_metric:
        raise ValueError(f"'{subject}' is one number per dataset: it takes no statistic")
    if is_metric and metrics is not None and subject not in metrics:
        raise ValueError(f"'{subject}' is not a metric, score, verdict or dataset_level column")
    if rhs.startswith("reference."):
        stat = rhs.removeprefix("reference.")
        if not is_metric or stat not in REFERENCE_STATISTICS:
            raise ValueError(f"'{rhs}': a metric compares with reference.({'|'.join(REFERENCE_STATISTICS)})")
        return MetricCheck(subject, (statistic or "mean") if is_metric else None, op, reference=stat)
    try:
        number = float(rhs)
    except ValueError:
        raise ValueError(f"'{rhs}' is not a number or reference.<statistic>") from None
    return MetricCheck(subject, (statistic or "mean") if is_metric else None, op, number=number)


@dataclass
class Result:
    """What one check found on one dataset."""

    check: str
    kind: str  # metric, sql, change
    severity: str
    status: str  # pass, fail, skipped, error
    message: str
    value: float | None = None
    threshold: float | None = None
    failing_rows: int = 0
    sample: list[dict] = field(default_factory=list)


@dataclass
class Facts:
    """What the checks of one dataset read, gathered once: per-metric statistics, dataset_level,
    score, verdict and certification failures, the reference profile, and the previous run."""

    metrics: dict[str, dict]
    level: dict
    score: float
    verdict: str
    certify_failures: list[dict]
    reference: dict | None
    critical_flags: dict[str, str]
    episode_ids: list[int]
    previous: dict | None = None  # the previous run: "run", "metrics" (name -> row), or None


def _fmt(value) -> str:
    return "NULL" if value is None else f"{value:.4g}" if isinstance(value, float) else str(value)


def metric_result(spec, facts: Facts, failing_episodes) -> Result:
    """Evaluate one metric check. ``failing_episodes(metric, op, threshold)`` lists the episodes
    that break it, for the sample."""
    check = parse_metric_check(spec.text)
    where = f"reference {facts.reference['name']}" if facts.reference else "no reference"
    if check.subject == "verdict":
        ok = OPERATORS[check.op](facts.verdict.replace(" ", "_"), check.verdict)
        rows = [{"rule": f["rule"], "message": f["message"]} for f in facts.certify_failures]
        return Result(spec.text, "metric", spec.severity, "pass" if ok else "fail", f"verdict is {facts.verdict}",
                      failing_rows=0 if ok else len(rows), sample=[] if ok else rows[:SAMPLE_ROWS])
    if check.subject == "score":
        value = facts.score
    elif check.subject in DATASET_LEVEL:
        value = facts.level.get(check.subject)
    else:
        row = facts.metrics.get(check.subject)
        value = None if row is None else row.get(check.statistic)
    threshold = check.number
    if check.reference is not None:
        ref = ((facts.reference or {}).get("metrics") or {}).get(check.subject) or {}
        threshold = ref.get(check.reference)
        if threshold is None:
            return Result(spec.text, "metric", spec.severity, "skipped",
                          f"{check.reference} of {check.subject} is unknown ({where})", value=value)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return Result(spec.text, "metric", spec.severity, "skipped", f"{check.subject} is undefined on this dataset",
                      threshold=threshold)
    ok = OPERATORS[check.op](value, threshold)
    shown = f"{check.statistic}({check.subject})" if check.statistic not in (None, "mean") else check.subject
    message = f"{shown} = {_fmt(value)}, {'within' if ok else 'beyond'} {check.op} {_fmt(threshold)}"
    sample, count = [], 0
    if not ok and check.statistic is not None:
        sample, count = failing_episodes(check.subject, check.op, threshold)
    return Result(spec.text, "metric", spec.severity, "pass" if ok else "fail", message, value, threshold,
                  count, sample)


def change_result(spec, facts: Facts) -> Result:
    """Evaluate one change check against the previous run of the same dataset."""
    if facts.previous is None:
        return Result(spec.text, "change", spec.severity, "skipped", "no earlier run of this dataset to compare")
    before = facts.previous
    if spec.text == "episodes_removed":
        gone = sorted(set(before["run"]["episode_ids"] or []) - set(facts.episode_ids))
        return Result(spec.text, "change", spec.severity, "fail" if gone else "pass",
                      f"{len(gone)} episodes of the previous run are gone" if gone else "no episode removed",
                      failing_rows=len(gone), sample=[{"episode_index": e} for e in gone[:SAMPLE_ROWS]])
    if spec.text == "new_critical_flags":
        old = set(before["run"]["critical_flags"] or [])
        new = [{"flag": k, "message": m} for k, m in facts.critical_flags.items() if k not in old]
        return Result(spec.text, "change", spec.severity, "fail" if new else "pass",
                      f"{len(new)} new critical flags" if new else "no new critical flag",
                      failing_rows=len(new), sample=new[:SAMPLE_ROWS])
    wanted = spec.options.get("metrics")
    moved, redefined = [], []
    for name, now in facts.metrics.items():
        if wanted and name not in wanted:
            continue
        prev = before["metrics"].get(name)
        if prev is None or prev["mean"] is None or now.get("mean") is None:
            continue
        if prev["macro_key"] != now.get("macro_key"):
            redefined.append(name)  # a new definition: a jump is not drift
            continue
        width = (prev["ci_high"] or 0) - (prev["ci_low"] or 0)
        if abs(now["mean"] - prev["mean"]) > max(width, now.get("negligible") or 0):
            moved.append({"metric": name, "before": prev["mean"], "after": now["mean"], "interval": width})
    note = f"; redefined since: {', '.join(redefined)}" if redefined else ""
    return Result(spec.text, "change", spec.severity, "fail" if moved else "pass",
                  (f"{len(moved)} metrics moved beyond their interval: {', '.join(r['metric'] for r in moved)}"
                   if moved else "no metric moved beyond its interval") + note,
                  failing_rows=len(moved), sample=moved[:SAMPLE_ROWS])


@dataclass
class SqlCheck:
    """A file of the project's checks/ folder: a query whose rows are the failures."""

    name: str
    severity: str
    description: str
    sql: str
    path: Path
    datasets: tuple[str, ...] = ()  # only these datasets of the project (default: every one)

    def applies_to(self, dataset: str) -> bool:
        return not self.datasets or dataset in self.datasets


def sql_checks(folder: Path) -> list[SqlCheck]:
    """Every ``*.sql`` in ``folder`` (none where it is absent), header lines `-- name:`,
    `-- severity: warn|error`, `-- description:` and `-- datasets: a, b` (default: all) first."""
    if not folder.is_dir():
        return []
    found = []
    for path in sorted(folder.glob("*.sql")):
        header, body = split_header(path.read_text(encoding="utf-8"))
        severity = header.get("severity", "error")
        if severity not in ("warn", "error"):
            raise BadInput(path, f"severity: '{severity}' is not warn or error")
        body = body.rstrip(";")
        if not body:
            raise BadInput(path, "holds no query")
        only = tuple(d.strip() for d in header.get("datasets", "").split(",") if d.strip())
        found.append(SqlCheck(header.get("name") or path.stem, severity, header.get("description", ""), body, path,
                              only))
    return found
