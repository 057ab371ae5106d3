"""The 0-100 quality score: each metric scored per episode through its curve, four dimensions.

The curves are data: ``sql/reports/score_curves.csv`` (metric, dimension, control mode, weight,
good, bad, why; a metric whose meaning changes with how the actions command the robot has a curve
per control mode, the others one for ``any``) and ``sql/reports/score_dimensions.csv`` (the points
each dimension is worth); docs/scoring.md is generated from them (``python -m
calibra.reports.score``). Against a reference, each metric's curve starts where the reference's
episodes stop: an episode as good as 90% of the reference's scores full marks, one a whole
curve-width worse scores none.
"""

from __future__ import annotations

import sys
from urllib.parse import quote

from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.exit_codes import ExitCode
from calibra.reports.profile import control_mode as resolve_control_mode
from calibra.reports.profile import scalar_metrics
from calibra.reports.query import fetch_rows, rows_table
from calibra.reports.tables import read_csv

CURVES_CSV = "reports/score_curves.csv"
DIMENSIONS_CSV = "reports/score_dimensions.csv"
# (lowest score, category, shields.io colour), best first.
CATEGORIES = ((90, "Excellent", "brightgreen"), (75, "Good", "green"), (60, "Fair", "yellow"),
              (40, "Poor", "orange"), (0, "Critical", "red"))
PASS_SCORE, FAIL_SCORE = 75, 40  # exit 0 at or above PASS, 2 below FAIL, 1 between


def curves(control_mode: str = "position") -> list[dict]:
    """The curves that apply to actions of ``control_mode`` (position or velocity)."""
    return [c for c in read_csv(CURVES_CSV) if c["control_mode"] in ("any", control_mode)]


def dimensions() -> list[dict]:
    return read_csv(DIMENSIONS_CSV)


def relative_to(reference: dict, rows: list[dict]) -> list[dict]:
    """The curves moved onto a reference profile's spread (metrics it does not hold keep theirs)."""
    out = []
    for c in rows:
        spread = (reference.get("metrics") or {}).get(c["metric"]) or {}
        width = abs(c["bad"] - c["good"])
        if spread.get("p90") is None or spread.get("p10") is None:
            out.append(c)
        elif c["good"] < c["bad"]:  # lower is better: start at the reference's 90th percentile
            out.append({**c, "good": spread["p90"], "bad": spread["p90"] + width})
        else:
            out.append({**c, "good": spread["p10"], "bad": spread["p10"] - width})
    return out


def category(score: float) -> tuple[str, str]:
    return next((name, colour) for low, name, colour in CATEGORIES if score >= low)


def exit_code(score: float) -> ExitCode:
    if score >= PASS_SCORE:
        return ExitCode.OK
    return ExitCode.WARN if score >= FAIL_SCORE else ExitCode.FAIL


def run_on_curves(cat: Catalog, template: str, rows: list[dict]) -> list[dict]:
    """Run ``sql/<template>.sql`` (which includes episode_points) with ``rows`` as the score_curves
    table, over the curve metrics this dataset has."""
    present = set(scalar_metrics(cat))
    with rows_table(cat.con, "score_curves", rows):
        sql = catalog.render(template, metric_columns=[c["metric"] for c in rows if c["metric"] in present])
        return fetch_rows(cat.con, sql)


def score(cat: Catalog, reference: dict | None = None, control_mode: str | None = None) -> dict:
    """The score of an open dataset as plain data (what ``calibra score --json`` prints).
    ``control_mode``: position or velocity (default: as calibra.reports.profile.control_mode
    resolves it: the reference's, else what landing recorded, else what the frames show, else position).

    Returns:
        ``score`` (0-100), ``category``, ``dimensions`` (name -> points, max_points, metrics),
        ``unmeasured`` (dimensions without any metric value, left out of the total), ``reference``,
        ``control_mode`` and ``notes``.
    """
    mode, guessed = resolve_control_mode(cat, reference, control_mode)
    rows = curves(mode)
    if reference is not None:
        rows = relative_to(reference, rows)
    scored = run_on_curves(cat, "reports/score", rows)
    result_dims, earned, possible, unmeasured = {}, 0.0, 0.0, []
    for dim in dimensions():
        mine = [r for r in scored if r["dimension"] == dim["dimension"]]
        measured = [r for r in mine if r["n_episodes"]]
        weight = sum(r["weight"] for r in measured)
        fraction = sum(r["weight"] * r["points"] for r in measured) / weight if weight else None
        points = dim["max_points"] * fraction if fraction is not None else None
        result_dims[dim["dimension"]] = {
            "points": points, "max_points": dim["max_points"], "description": dim["description"],
            "metrics": [{k: r[k] for k in ("metric", "weight", "good", "bad", "n_episodes", "points", "mean",
                                           "episodes_below_half")} for r in mine],
        }
        if points is None:
            unmeasured.append(dim["dimension"])
        else:
            earned += points
            possible += dim["max_points"]
    total = 100.0 * earned / possible if possible else 0.0
    name, colour = category(total)
    return {
        "dataset": cat.folder.name,
        "source": cat.info["source"],
        "score": round(total, 1),
        "category": name,
        "colour": colour,
        "dimensions": result_dims,
        "unmeasured": unmeasured,
        "reference": reference["name"] if reference else None,
        "control_mode": mode,
        "notes": [guessed] if guessed else [],
    }


def badge(result: dict) -> str:
    """A shields.io Markdown badge for the score."""
    # shields.io reads '-' as its separator and '_' as a space: double them; escape the rest.
    def part(text: str) -> str:
        return quote(text.replace("-", "--").replace("_", "__"), safe="")

    label, message = part("calibra score"), part(f"{result['score']:.0f}/100 {result['category']}")
    return f"![calibra score](https://img.shields.io/badge/{label}-{message}-{result['colour']})"


def markdown() -> str:
    """docs/scoring.md: the dimensions and every curve, from the CSV files."""
    lines = ["# Scoring curves", "",
             f"Generated from `sql/{DIMENSIONS_CSV}` and `sql/{CURVES_CSV}` by `python -m calibra.reports.score`;",
             "edit the CSV files, not this page.", "",
             "Each episode's value of a metric earns 1 point at `good` or better and 0 at `bad` or worse,",
             "linearly between (good < bad: lower is better). A metric's points are their mean over the",
             "episodes where it is defined; a dimension's points are the weighted mean of its metrics' times",
             "what the dimension is worth; the score is the points earned over the points of the measured",
             "dimensions, times 100. With `--reference NAME` each curve starts at the reference's 90th",
             "percentile (10th where higher is better) and keeps its width.", "",
             "A metric with a curve per control mode (position, velocity) is scored by the one for the "
             "dataset's mode (`--control-mode`, else the reference's, else what the frames show, else "
             "position); `any` applies to both.", "",
             f"Categories: {', '.join(f'{n} ≥ {lo}' for lo, n, _ in CATEGORIES[:-1])}, else Critical. "
             f"Exit code 0 at {PASS_SCORE} or more, 1 from {FAIL_SCORE} to {PASS_SCORE}, 2 below {FAIL_SCORE}.", "",
             "| dimension | points | what it measures |", "| --- | ---: | --- |"]
    lines += [f"| {d['dimension']} | {d['max_points']} | {d['description']} |" for d in dimensions()]
    lines += ["", "| metric | dimension | control mode | weight | good | bad | why |",
              "| --- | --- | --- | ---: | ---: | ---: | --- |"]
    lines += [f"| `{c['metric']}` | {c['dimension']} | {c['control_mode']} | {c['weight']} | {c['good']:g} | "
              f"{c['bad']:g} | {c['why']} |" for c in read_csv(CURVES_CSV)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(markdown())
