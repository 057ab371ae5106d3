"""The claim registry: falsifiable statements about metrics on classes of datasets, ``claims/*.json``.

A claim names a metric, a statistic of it (a reference profile's mean, p10, p50 or p90, or a
dataset-level value), the class of datasets it is about (profile fields and the values they may
take) and the condition every dataset of that class should meet. Its evidence is what each
reference profile of the class gives: the value and whether it meets the condition. Evidence is
computed from the profiles (``calibra claims --update``) and checked against them
(``calibra claims --check``), never written by hand, and confidence is derived from how many
profiles support the claim: 0 NOT VALIDATED, 1 LOW, 2 MEDIUM, 3-4 HIGH, 5+ STRONG.
"""

import json
import math
import operator
import sys
from pathlib import Path

from calibra.confidence import label
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.resources import data_dir

CLAIMS_DIR = "claims"
OPERATORS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}
REQUIRED = ("id", "status", "assertion", "metric", "statistic", "dataset_class", "condition", "falsification",
            "interpretation", "evidence", "pending_tests")


def folder() -> Path:
    return data_dir(CLAIMS_DIR)


def load_all(path: Path | None = None) -> list[dict]:
    """Every claim file, each checked for the fields a claim must have."""
    out = []
    for p in sorted((path or folder()).glob("*.json")):
        try:
            claim = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise BadInput(p, f"is not a readable claim ({exc})") from None
        missing = [k for k in REQUIRED if k not in claim]
        if missing:
            raise BadInput(p, f"is not a claim: it lacks {', '.join(missing)}")
        if claim["condition"].get("op") not in OPERATORS:
            raise BadInput(p, f"condition op must be one of {', '.join(OPERATORS)}")
        claim["path"] = str(p)
        out.append(claim)
    return out


def in_class(claim: dict, profile: dict) -> bool:
    """Whether a reference profile belongs to the class of datasets the claim is about."""
    return all(profile.get(field) in allowed for field, allowed in claim["dataset_class"].items())


def value_of(profile: dict, metric: str, statistic: str) -> float | None:
    if statistic == "dataset":
        value = (profile.get("dataset_level") or {}).get(metric)
    else:
        value = ((profile.get("metrics") or {}).get(metric) or {}).get(statistic)
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else None


def holds(claim: dict, value: float) -> bool:
    c = claim["condition"]
    return OPERATORS[c["op"]](value, c["value"])


def evidence_from(claim: dict, references: dict[str, dict]) -> list[dict]:
    """What every reference profile of the claim's class says: its value and whether it supports."""
    out = []
    for name, profile in sorted(references.items()):
        if not in_class(claim, profile):
            continue
        value = value_of(profile, claim["metric"], claim["statistic"])
        if value is not None:
            out.append({"reference": name, "value": value, "supports": holds(claim, value)})
    return out


def confidence(claim: dict) -> str:
    return label(sum(1 for e in claim["evidence"] if e["supports"]))


def summary(claim: dict) -> dict:
    supports = [e for e in claim["evidence"] if e["supports"]]
    contradicts = [e for e in claim["evidence"] if not e["supports"]]
    return {
        "id": claim["id"], "status": claim["status"], "assertion": claim["assertion"],
        "metric": claim["metric"], "statistic": claim["statistic"], "condition": claim["condition"],
        "confidence": confidence(claim), "supporting": len(supports), "contradicting": len(contradicts),
        "contradicted_by": [f"{e['reference']} ({e['value']:.4g})" for e in contradicts],
        "pending_tests": claim["pending_tests"],
    }


def stale_definitions(profile: dict, registry: dict) -> list[str]:
    """The metrics whose definition in ``registry`` is not the one ``profile`` was made with."""
    made_with = profile.get("macro_keys") or {}
    return sorted(name for name, m in registry.items()
                  if name in profile.get("metrics", {}) and made_with.get(name) != m.key)


def check(claims: list[dict], references: dict[str, dict], registry: dict | None = None) -> list[str]:
    """Problems that make the registry untrustworthy; empty when it is sound. With ``registry``
    (the metric definitions), a reference profile made by other definitions is one."""
    problems = []
    for name, profile in sorted((registry is not None and references or {}).items()):
        stale = stale_definitions(profile, registry)
        if stale:
            problems.append(f"reference {name} was made with other definitions of {', '.join(stale[:5])}"
                            f"{' and more' if len(stale) > 5 else ''} than the code's: re-run "
                            "python experiments/make_references.py, then calibra claims --update")
    active = [c for c in claims if c["status"] == "active"]
    if len(active) > len(references):
        problems.append(f"{len(active)} active claims but only {len(references)} reference profiles: "
                        "add profiles (calibra profile) or retire claims")
    ids = [c["id"] for c in claims]
    for dup in sorted({i for i in ids if ids.count(i) > 1}):
        problems.append(f"claim id {dup} is used twice")
    for claim in claims:
        for e in claim["evidence"]:
            if e["reference"] not in references:
                problems.append(f"{claim['id']} cites reference '{e['reference']}', which does not exist")
        stored = {(e["reference"], e["supports"]): e["value"] for e in claim["evidence"]}
        fresh = {(e["reference"], e["supports"]): e["value"] for e in evidence_from(claim, references)}
        if set(stored) != set(fresh) or any(not math.isclose(stored[k], fresh[k], rel_tol=1e-6, abs_tol=1e-12)
                                            for k in stored if k in fresh):
            problems.append(f"{claim['id']}'s evidence is not what the reference profiles give: "
                            "run calibra claims --update")
    return problems


def update(claims: list[dict], references: dict[str, dict]) -> list[str]:
    """Recompute every claim's evidence from the profiles and rewrite the files that changed."""
    changed = []
    for claim in claims:
        fresh = evidence_from(claim, references)
        if fresh != claim["evidence"]:
            claim["evidence"] = fresh
            body = {k: v for k, v in claim.items() if k != "path"}
            ws.write_text(Path(claim["path"]), json.dumps(body, indent=2) + "\n")
            changed.append(claim["id"])
    return changed


def for_metric(claims: list[dict], metric: str, profile: dict) -> list[dict]:
    """Active claims about ``metric`` on the class of datasets ``profile`` belongs to."""
    return [c for c in claims if c["status"] == "active" and c["metric"] == metric and in_class(c, profile)]


def markdown(claims: list[dict]) -> str:
    """docs/claims.md, from the claim files."""
    lines = ["# Claims", "",
             "Generated from `claims/*.json` by `python -m calibra.reports.claims`; edit the JSON, then run",
             "`calibra claims --update` (evidence from the reference profiles) and regenerate this page.",
             "Confidence counts the reference profiles that support a claim: 0 NOT VALIDATED, 1 LOW,",
             "2 MEDIUM, 3-4 HIGH, 5+ STRONG. A contradicting profile is listed, never hidden.", ""]
    for claim in claims:
        s = summary(claim)
        c = claim["condition"]
        cls = "; ".join(f"{k} in {', '.join(map(str, v))}" for k, v in claim["dataset_class"].items())
        lines += [f"## {claim['id']}: {claim['assertion']}", "",
                  f"- status: {claim['status']}; confidence **{s['confidence']}** "
                  f"({s['supporting']} supporting, {s['contradicting']} contradicting)",
                  f"- metric: `{claim['metric']}` ({claim['statistic']}) {c['op']} {c['value']:g}, "
                  f"on datasets with {cls}",
                  f"- falsified by: {claim['falsification']}",
                  f"- when worse: {claim['interpretation']['worse']}"]
        if claim["interpretation"].get("better"):
            lines.append(f"- when better: {claim['interpretation']['better']}")
        lines += ["", "| reference | value | supports |", "| --- | ---: | --- |"]
        lines += [f"| {e['reference']} | {e['value']:.4g} | {'yes' if e['supports'] else '**no**'} |"
                  for e in claim["evidence"]] or ["| (none yet) | | |"]
        if claim["pending_tests"]:
            lines += ["", "Pending: " + "; ".join(claim["pending_tests"])]
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.stdout.write(markdown(load_all()))
