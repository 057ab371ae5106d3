"""The dataset quality card: certification badge, score and a per-metric status table, as Markdown.

The card sits between two HTML comments so it can replace itself in a README (``calibra card
--push`` does that on the Hub) without touching the rest of the file.
"""

import datetime
from urllib.parse import quote

import jinja2

from calibra import __version__
from calibra.engine.open import Catalog
from calibra.reports import audit as audit_report
from calibra.reports import certify as certify_report
from calibra.reports import predict as predict_report
from calibra.reports import score as score_report

START, END = "<!-- calibra-card:start -->", "<!-- calibra-card:end -->"
VERDICT_COLOUR = {"CERTIFIED": "brightgreen", "PROVISIONALLY CERTIFIED": "yellow", "NOT CERTIFIED": "red"}
STATUS = {"pass": "✅", "warn": "⚠️", "fail": "❌"}
_RANK = {"fail": 3, "warn": 2, "pass": 1}

_env = jinja2.Environment(loader=jinja2.PackageLoader("calibra.reports", "templates"),
                          undefined=jinja2.StrictUndefined, keep_trailing_newline=True)


def _fmt(value) -> str:
    return "—" if value is None else f"{value:.4g}"


def certification_badge(verdict: str) -> str:
    message = quote(verdict.replace("-", "--"), safe="")
    return f"![calibra](https://img.shields.io/badge/calibra-{message}-{VERDICT_COLOUR[verdict]})"


def card(cat: Catalog, reference: dict | None = None, policy: str | None = None,
         control_mode: str | None = None) -> dict:
    """The card as Markdown, with the certification and score it shows."""
    certification = certify_report.certify(cat, reference, policy, control_mode)
    score = score_report.score(cat, reference, control_mode)
    prediction = predict_report.predict(cat, policy, reference, score)
    outcome: dict[str, str] = {}
    for rule in certification["rules"]:
        if rule["outcome"] in _RANK and _RANK[rule["outcome"]] > _RANK.get(outcome.get(rule["metric"]), 0):
            outcome[rule["metric"]] = rule["outcome"]
    metrics = [{"metric": m["metric"], "analyzer": m["analyzer"],
                "value": f"{_fmt(m['mean'])} [{_fmt(m['ci_low'])}, {_fmt(m['ci_high'])}]",
                "status": STATUS.get(outcome.get(m["metric"]), "·")}
               for m in audit_report.audit(cat, outlier_limit=0)["metrics"]]
    markdown = _env.get_template("card.md.j2").render(
        start_marker=START, end_marker=END, certification=certification, score=score, prediction=prediction,
        certification_badge=certification_badge(certification["verdict"]), score_badge=score_report.badge(score),
        dataset=audit_report.summary(cat), metrics=metrics, version=__version__,
        date=datetime.date.today().isoformat())
    return {"markdown": markdown, "verdict": certification["verdict"], "score": score["score"],
            "category": score["category"], "predicted": prediction["predicted"], "interval": prediction["interval"],
            "level": prediction["level"]}


def replace_card(readme: str, markdown: str) -> str:
    """``readme`` with its card replaced by ``markdown``, or the card appended (after any YAML header)."""
    start, end = readme.find(START), readme.find(END)
    if start != -1 and end > start:
        return readme[:start] + markdown.rstrip("\n") + readme[end + len(END):]
    if not readme.strip():
        return markdown
    return readme.rstrip("\n") + "\n\n" + markdown
