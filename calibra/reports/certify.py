"""Certification: CERTIFIED / PROVISIONALLY CERTIFIED / NOT CERTIFIED, with a remediation list.

The rules are data, ``sql/reports/certify_rules.csv``: one row per rule, control mode and policy
family, holding the statistic it reads, a warning and a failure threshold and what to do. The
query ``sql/reports/certify.sql`` evaluates the rules that apply. Critical landing, clock and
integrity findings fail certification; their warnings warn. Against a reference, a metric worse
than the reference's 90th percentile (10th where higher is better) is a warning too.
"""

from __future__ import annotations

from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.exit_codes import ExitCode
from calibra.reports.audit import POLICY_CHUNKS
from calibra.reports.profile import control_mode as resolve_control_mode
from calibra.reports.profile import scalar_metrics
from calibra.reports.query import fetch_rows, rows_table
from calibra.reports.tables import read_csv

RULES_CSV = "reports/certify_rules.csv"
FINDING_REMEDIATION_CSV = "reports/finding_remediation.csv"  # what to do about each kind of finding
VERDICTS = {ExitCode.OK: "CERTIFIED", ExitCode.WARN: "PROVISIONALLY CERTIFIED", ExitCode.FAIL: "NOT CERTIFIED"}
# Flags that certification reads besides its rules: what landing and the clock found (integrity
# counts are rules of their own).
FLAG_SOURCES = ("landing", "timing", "stats")


def rules() -> list[dict]:
    return read_csv(RULES_CSV)


def finding_remedies() -> dict[str, str]:
    """check -> what to do about a finding of that kind."""
    return {r["check"]: r["remediation"] for r in read_csv(FINDING_REMEDIATION_CSV)}


def _item(rule: str, metric, message: str, remediation: str, episodes=None, value=None, threshold=None) -> dict:
    return {"rule": rule, "metric": metric, "message": message, "remediation": remediation,
            "episodes": list(episodes or []), "value": value, "threshold": threshold}


def run_rules(cat: Catalog, template: str, params: dict) -> list[dict]:
    """``sql/<template>.sql`` run with certify_rules.csv as the temporary ``certify_rules`` table."""
    with rows_table(cat.con, "certify_rules", rules()):
        return fetch_rows(cat.con, catalog.render(template, metric_columns=scalar_metrics(cat)), params)


def findings(cat: Catalog, sources=FLAG_SOURCES) -> list[dict]:
    """The critical and warning flags certification reads besides its rules, from ``sources``."""
    return fetch_rows(cat.con, catalog.render("reports/certify_findings"), {"sources": list(sources)})


def _rule_items(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    failures, warnings = [], []
    for r in rows:
        if r["outcome"] not in ("fail", "warn"):
            continue
        level = "fail" if r["outcome"] == "fail" else "warn"
        threshold = r[level]
        word = "above" if r["direction"] == "above" else "below"
        shown = ", ".join(map(str, r["worst_episodes"])) or "see the flags"
        item = _item(r["rule"], r["metric"],
                     f"{r['metric']} {r['statistic']} = {r['value']:.4g} is {word} the "
                     f"{'failure' if level == 'fail' else 'warning'} threshold {threshold:g}",
                     r["remediation"].replace("{episodes}", shown), r["worst_episodes"], r["value"], threshold)
        (failures if level == "fail" else warnings).append(item)
    return failures, warnings


def _flag_items(cat: Catalog) -> tuple[list[dict], list[dict]]:
    rows = findings(cat)
    remedies = finding_remedies()
    failures, warnings = [], []
    for r in rows:
        where = f" (episode {r['episode_index']})" if r["episode_index"] is not None else ""
        remedy = remedies.get(r["metric"], f"Investigate: {r['message']}")
        item = _item(r["metric"], None, r["message"] + where, remedy,
                     [r["episode_index"]] if r["episode_index"] is not None else [])
        (failures if r["severity"] == "critical" else warnings).append(item)
    return failures, warnings


def _reference_items(rows: list[dict], reference: dict, source: str) -> list[dict]:
    """Warnings where the dataset's mean is worse than the reference's 90% of episodes."""
    out = []
    for r in rows:
        spread = (reference.get("metrics") or {}).get(r["metric"]) or {}
        if r["mean"] is None or spread.get("p90") is None or r["better"] not in ("lower", "higher"):
            continue
        edge = spread["p90"] if r["better"] == "lower" else spread["p10"]
        worse = r["mean"] > edge if r["better"] == "lower" else r["mean"] < edge
        if worse and abs(r["mean"] - edge) > (r["negligible"] or 0):
            out.append(_item("worse_than_reference", r["metric"],
                             f"{r['metric']} mean {r['mean']:.4g} is worse than reference {reference['name']}'s "
                             f"{'90th' if r['better'] == 'lower' else '10th'} percentile {edge:.4g}",
                             f"Compare with the reference: calibra compare {source} {reference['name']}",
                             value=r["mean"], threshold=edge))
    return out


def certify(cat: Catalog, reference: dict | None = None, policy: str | None = None,
            control_mode: str | None = None, strict: bool = False) -> dict:
    """The certificate of an open dataset as plain data (what ``calibra certify --json`` prints).

    Returns:
        ``verdict``, ``exit_code``, ``warnings``, ``failures``, ``remediation`` (numbered steps),
        ``rules`` (every applicable rule with its value and outcome), ``control_mode``, ``policy``.
    """
    mode, guessed = resolve_control_mode(cat, reference, control_mode)
    notes = [guessed] if guessed else []
    rows = run_rules(cat, "reports/certify", {"chunk": POLICY_CHUNKS.get(policy, 0), "control_mode": mode,
                                              "policy": policy or ""})
    failures, warnings = _rule_items(rows)
    flag_failures, flag_warnings = _flag_items(cat)
    failures += flag_failures
    warnings += flag_warnings
    if reference is not None:
        means = fetch_rows(cat.con, catalog.render("reports/metric_means"))
        warnings += _reference_items(means, reference, cat.info["source"])
    if strict:
        failures, warnings = failures + warnings, []
    code = ExitCode.FAIL if failures else ExitCode.WARN if warnings else ExitCode.OK
    steps, seen = [], set()
    for item in failures + warnings:
        if item["remediation"] not in seen:
            seen.add(item["remediation"])
            steps.append(item["remediation"])
    return {
        "dataset": cat.folder.name,
        "source": cat.info["source"],
        "verdict": VERDICTS[code],
        "exit_code": int(code),
        "failures": failures,
        "warnings": warnings,
        "remediation": [f"{i}. {step}" for i, step in enumerate(steps, 1)],
        "rules": rows,
        "control_mode": mode,
        "policy": policy,
        "reference": reference["name"] if reference else None,
        "strict": strict,
        "notes": notes,
    }
