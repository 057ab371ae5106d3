"""The predicted success rate of a policy trained on a dataset, before any training.

Each feature is a badness between 0 (as good as it gets) and 1 (as bad as the curve goes): the
score's per-metric curves (1 - the metric's points over the episodes), the share of demonstrations
the source marks failed, of episodes holding NaN, and how far the episode count falls short of
what the policy family needs. The heuristic is multiplicative,

    predicted = ceiling * prod_k (1 - w_k * b_k)

with weights per policy family from ``sql/reports/predict_weights.csv`` (or, after ``calibra
calibrate``, the weights fitted on the workspace's measured outcomes). The heuristic is monotone:
a worse feature never raises it. Recorded outcomes of similar datasets then correct it by its
errors on them, by inverse-distance weighting on the feature vector.
"""

import json
import math
from pathlib import Path

from calibra.engine import workspace as ws
from calibra.engine.open import Catalog
from calibra.project import outcomes as outcome_store
from calibra.reports import score as score_report
from calibra.reports.audit import check_policy
from calibra.reports.query import fetch_rows
from calibra.reports.tables import read_csv

WEIGHTS_CSV = "reports/predict_weights.csv"
HEURISTIC_VERSION = "heuristic-1"
CEILING = 0.9  # the success rate a policy reaches on data without any defect the features see
EPISODES_NEEDED = {"act": 50, "diffusion": 100, "gr00t": 30, "pi0": 30, "bc": 50, None: 50}
LEVELS = ((0.75, "GOOD"), (0.5, "FAIR"), (0.25, "POOR"), (0.0, "CRITICAL"))
HALF_WIDTH = 0.2  # the uncalibrated heuristic's interval: it has not seen a single outcome
PRIOR_DISTANCE = 0.15  # the heuristic counts as an outcome this far away when outcomes are blended in
IDW_FLOOR = 0.02  # distances below this count as this (two runs on one dataset are not infinitely sure)
EXTRA_FEATURES = ("failed_demo_fraction", "nan_episode_fraction", "too_few_episodes")


def heuristic_weights(policy: str | None) -> tuple[dict[str, float], dict[str, str]]:
    """feature -> weight and feature -> why, for ``policy`` (its rows over the 'any' rows)."""
    weights, why = {}, {}
    rows = read_csv(WEIGHTS_CSV)
    for r in [r for r in rows if r["policy"] == "any"] + [r for r in rows if policy and r["policy"] == policy]:
        weights[r["feature"]], why[r["feature"]] = float(r["weight"]), r["why"]
    return weights, why


def fitted_path(home: Path, policy: str | None) -> Path | None:
    """The latest weights ``calibra calibrate`` fitted for ``policy`` (``all`` without one)."""
    folder = Path(home) / ws.PREDICTOR_DIR
    found = sorted(folder.glob(f"{policy or 'all'}-v*.json"), key=lambda p: int(p.stem.rsplit("-v", 1)[1])) \
        if folder.is_dir() else []
    return found[-1] if found else None


def model(home: Path | None, policy: str | None) -> dict:
    """The predictor in force: weights, ceiling, version and why each feature matters."""
    weights, why = heuristic_weights(policy)
    path = fitted_path(home, policy) if home is not None else None
    if path is None:
        return {"weights": weights, "ceiling": CEILING, "version": HEURISTIC_VERSION, "why": why,
                "interval_half_width": HALF_WIDTH, "seen": {}, "prior": weights}
    fitted = json.loads(path.read_text())
    return {"weights": {**weights, **fitted["weights"]}, "ceiling": fitted["ceiling"], "version": fitted["version"],
            "why": why, "interval_half_width": fitted.get("interval_half_width", HALF_WIDTH),
            "seen": fitted.get("seen_badness", {}), "prior": weights}


def features(cat: Catalog, policy: str | None, scored: dict) -> tuple[dict, dict]:
    """feature -> badness in [0, 1] (None where unmeasured), and feature -> the dataset's value;
    ``scored``: the dataset's score (against the reference and by the control mode predicted for)."""
    bad, value = {}, {}
    for dim in scored["dimensions"].values():
        for m in dim["metrics"]:
            bad[m["metric"]] = None if not m["n_episodes"] else min(1.0, max(0.0, 1.0 - m["points"]))
            value[m["metric"]] = m["mean"]
    row = fetch_rows(cat.con, "SELECT (SELECT count(*) FROM episodes) AS n, "
                           "(SELECT avg((NOT success)::INT) FROM episodes) AS failed, "
                           "(SELECT avg((nan_count > 0)::INT) FROM episode_metrics) AS nan")[0]
    need = EPISODES_NEEDED[policy]
    bad["failed_demo_fraction"], value["failed_demo_fraction"] = row["failed"], row["failed"]
    bad["nan_episode_fraction"], value["nan_episode_fraction"] = row["nan"], row["nan"]
    bad["too_few_episodes"], value["too_few_episodes"] = max(0.0, 1.0 - row["n"] / need), row["n"]
    return bad, value


def heuristic(bad: dict, m: dict) -> float:
    """The model ``m`` (see :func:`model`) on a feature vector. A fitted weight speaks for the
    badness its outcomes covered (``m["seen"]``, per feature); beyond it the heuristic's own weight
    takes over. Ten outcomes in which a feature never went past 0.2 say nothing of it at 1: fitted
    on them, a weight that explained a little elsewhere (a confound) had sunk whole datasets."""
    p = m["ceiling"]
    seen, prior = m.get("seen") or {}, m.get("prior") or {}
    for k, w in m["weights"].items():
        b = bad.get(k)
        if b is None:
            continue
        b = min(1.0, max(0.0, b))
        w = min(1.0, max(0.0, w))
        if k in seen and b > seen[k]:
            penalty = w * seen[k] + min(1.0, max(0.0, prior.get(k, w))) * (b - seen[k])
        else:
            penalty = w * b
        p *= 1.0 - min(1.0, penalty)
    return p


def distance(a: dict, b: dict) -> float | None:
    """RMS difference of two feature vectors over the features both measure (badness is 0-1 already)."""
    shared = [k for k in a if a.get(k) is not None and b.get(k) is not None]
    if not shared:
        return None
    return math.sqrt(sum((a[k] - b[k]) ** 2 for k in shared) / len(shared))


def blend(heuristic_value: float, bad: dict, recorded: list[dict], half_width: float, m: dict) -> dict:
    """The heuristic corrected by its errors on recorded outcomes of similar datasets (inverse-
    distance weighting of measured - predicted); the heuristic's own error weighs as an outcome
    PRIOR_DISTANCE away with an error of 0. Correcting errors, not replacing values, keeps what
    the heuristic says of this dataset's features where the neighbours differ from it."""
    near = []
    for r in recorded:
        d = distance(bad, r["features"])
        if d is not None:
            near.append((d, r, r["measured"] - heuristic(r["features"], m)))
    if not near:
        return {"predicted": heuristic_value, "half_width": half_width, "used": [], "alpha": 0.0}
    w = [1.0 / max(d, IDW_FLOOR) ** 2 for d, _, _ in near]
    total = sum(w) + 1.0 / PRIOR_DISTANCE ** 2
    weighted_error = sum(wi * e for wi, (_, _, e) in zip(w, near, strict=True))
    correction = weighted_error / total
    alpha = sum(w) / total
    mean_error = weighted_error / sum(w)
    spread = math.sqrt(sum(wi * (e - mean_error) ** 2 for wi, (_, _, e) in zip(w, near, strict=True)) / sum(w))
    used = sorted(({"dataset": r["dataset"], "policy": r["policy"], "measured": r["measured"],
                    "distance": round(d, 4), "recorded_at": str(r["recorded_at"])} for d, r, _ in near),
                  key=lambda u: u["distance"])
    return {"predicted": heuristic_value + correction,
            "half_width": (1 - alpha) * half_width + alpha * (spread + 0.05), "used": used, "alpha": alpha}


def level(p: float) -> str:
    return next(name for low, name in LEVELS if p >= low)


def estimate(bad: dict, home: Path | None, policy: str | None, reference: str | None = None,
             control_mode: str = "position") -> dict:
    """The prediction for a feature vector: the model in force at ``home`` (fitted or heuristic),
    corrected by the outcomes recorded there whose features were scored the same way (against the
    same reference, or none, and by the same control mode's curves)."""
    m = model(home, policy)
    base = heuristic(bad, m)
    recorded = outcome_store.load(home, policy, reference, any_reference=False, control_mode=control_mode) \
        if home is not None else []
    blended = blend(base, bad, recorded, m["interval_half_width"], m)
    p = min(1.0, max(0.0, blended["predicted"]))
    half = blended["half_width"]
    return {"predicted": p, "interval": [max(0.0, p - half), min(1.0, p + half)], "heuristic": base, "model": m,
            "used": blended["used"], "alpha": blended["alpha"]}


def predict(cat: Catalog, policy: str | None = None, reference: dict | None = None,
            scored: dict | None = None, control_mode: str | None = None) -> dict:
    """The prediction for an open dataset as plain data (what ``calibra predict --json`` prints);
    ``scored``: its score against ``reference`` and ``control_mode``, where the caller computed it
    already. ``control_mode``: position or velocity (default: as score resolves it), which
    picks the score curves the features are read through."""
    check_policy(policy)
    scored = scored or score_report.score(cat, reference, control_mode)
    bad, value = features(cat, policy, scored)
    e = estimate(bad, cat.folder.parents[1], policy, reference["name"] if reference else None,
                 scored["control_mode"])
    m, base = e["model"], e["heuristic"]
    penalties = []
    for k, w in m["weights"].items():
        b = bad.get(k)
        if not b or w <= 0:
            continue
        without = heuristic({**bad, k: 0.0}, m)
        penalties.append({"feature": k, "value": value.get(k), "badness": round(b, 4), "weight": w,
                          "points": round(100 * (without - base), 2), "why": m["why"].get(k, "")})
    penalties.sort(key=lambda p: -p["points"])
    return {
        "dataset": cat.folder.name, "source": cat.info["source"], "policy": policy,
        "reference": reference["name"] if reference else None, "control_mode": scored["control_mode"],
        "notes": scored["notes"], "predicted": round(e["predicted"], 4),
        "interval": [round(x, 4) for x in e["interval"]],
        "level": level(e["predicted"]), "heuristic": round(base, 4), "predictor_version": m["version"],
        "penalties": penalties[:8], "features": bad,
        "outcomes_used": {"n": len(e["used"]), "weight": round(e["alpha"], 3), "nearest": e["used"][:5]},
        "next_steps": _next_steps(penalties, cat.info["source"]),
        "fingerprint": cat.info.get("fingerprint"),
    }


NEXT_STEPS = {
    "failed_demo_fraction": "Drop the demonstrations marked failed: calibra prune {src} --keep 1.0 --export DIR",
    "nan_episode_fraction": "Repair or drop the episodes with NaN: calibra fix {src} --out DIR --drop-flagged critical",
    "too_few_episodes": "Record more demonstrations: the policy family needs more to generalise",
    "jerk_spike_rate": "Smooth the spikes: calibra cure {src} --out DIR --remedy smooth",
    "dropout_rate": "Fill the dropped frames: calibra cure {src} --out DIR --remedy interpolate",
    "jitter_cv": "Resample onto a uniform clock: calibra cure {src} --out DIR --remedy interpolate",
    "static_fraction": "Trim the idle starts and ends: calibra cure {src} --out DIR --remedy trim",
    "near_duplicate": "Prune the near-duplicates: calibra prune {src} --keep 0.8",
}


def _next_steps(penalties: list[dict], source: str) -> list[str]:
    steps = [NEXT_STEPS[p["feature"]].format(src=source) for p in penalties[:5] if p["feature"] in NEXT_STEPS]
    if not steps and penalties:
        steps.append(f"Look at the episodes behind {penalties[0]['feature']}: calibra audit {source}")
    return steps


def record_outcome(cat: Catalog, measured: float, policy: str | None, note: str | None,
                   reference: dict | None = None, control_mode: str | None = None) -> dict:
    """Store the measured success rate of a policy trained on this dataset (its features scored
    against ``reference`` and by ``control_mode``'s curves, as the prediction shown was); returns
    the record."""
    check_policy(policy)
    outcome_store.check_rate(measured)
    home = cat.folder.parents[1]
    prediction = predict(cat, policy, reference, control_mode=control_mode)
    row = {"dataset": cat.folder.name, "source": cat.info["source"], "fingerprint": cat.info.get("fingerprint"),
           "policy": policy, "measured": float(measured), "predicted": prediction["predicted"],
           "predictor_version": prediction["predictor_version"], "features": prediction["features"],
           "reference": reference["name"] if reference else None, "control_mode": prediction["control_mode"],
           "metric_means": {p["feature"]: p["value"] for p in prediction["penalties"]}, "note": note}
    path = outcome_store.record(home, row)
    return {**row, "file": str(path), "prediction": prediction}
