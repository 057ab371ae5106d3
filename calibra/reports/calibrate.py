"""Re-fit the predictor on a workspace's measured outcomes (``calibra calibrate``).

The model keeps its form, ceiling * prod_k (1 - w_k * b_k): monotone in every feature, weights
bounded to [0, 1], and regularised toward the heuristic's weights, so ten outcomes move it only
as far as they agree. Scored by leave-one-out: each outcome predicted by the model fitted on the
others, before (the model in force) and after.
"""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path

from scipy.optimize import minimize
from scipy.stats import spearmanr

from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import np
from calibra.project import outcomes as outcome_store
from calibra.reports.audit import check_policy
from calibra.reports.predict import CEILING, fitted_path, heuristic, heuristic_weights, model

MIN_OUTCOMES = 10
RIDGE = 0.05  # pull toward the heuristic's weights, per weight, against the mean squared error


def _fit(X: np.ndarray, y: np.ndarray, w0: np.ndarray, c0: float) -> tuple[np.ndarray, float]:
    def predict(theta):
        return theta[0] * np.prod(1.0 - theta[1:] * X, axis=1)

    def loss(theta):
        return float(np.mean((predict(theta) - y) ** 2) + RIDGE * (np.mean((theta[1:] - w0) ** 2)
                                                                   + (theta[0] - c0) ** 2))

    start = np.concatenate([[c0], w0])
    bounds = [(0.05, 1.0)] + [(0.0, 1.0)] * len(w0)
    best = minimize(loss, start, method="L-BFGS-B", bounds=bounds)
    return best.x[1:], float(best.x[0])


def _fitted_model(names: list[str], weights: np.ndarray, ceiling: float, X: np.ndarray, prior: dict) -> dict:
    """A fit as predict's model: its weights, ceiling, and the badness of each feature it saw."""
    return {"weights": dict(zip(names, weights.tolist(), strict=True)), "ceiling": ceiling,
            "seen": dict(zip(names, X.max(axis=0).tolist(), strict=True)), "prior": prior}


def _score(pred: np.ndarray, y: np.ndarray) -> dict:
    rho = spearmanr(pred, y).statistic if len(set(np.round(pred, 9))) > 1 and len(set(y)) > 1 else None
    return {"mae": round(float(np.mean(np.abs(pred - y))), 4),
            "spearman": None if rho is None or not np.isfinite(rho) else round(float(rho), 4)}


def calibrate(home: Path, policy: str | None = None) -> dict:
    """Fit, score and store the weights; returns the report (what ``calibra calibrate --json`` prints)."""
    check_policy(policy)
    rows = outcome_store.load(home, policy)
    if len(rows) < MIN_OUTCOMES:
        who = f" for policy {policy}" if policy else ""
        raise BadInput(Path(home) / ws.OUTCOMES_DIR,
                       f"holds {len(rows)} outcome(s){who}; calibrate needs {MIN_OUTCOMES}: record "
                       f"{MIN_OUTCOMES - len(rows)} more with calibra predict DATASET --record-outcome RATE")
    current = model(home, policy)
    prior, _ = heuristic_weights(policy)  # always the shipped heuristic: a fit is never pulled toward an
    names = sorted(prior)                 # earlier fit that saw the outcome it is scored on
    X = np.array([[min(1.0, max(0.0, r["features"].get(k) or 0.0)) for k in names] for r in rows])
    y = np.array([r["measured"] for r in rows])
    w0, c0 = np.array([prior[k] for k in names]), CEILING
    before = np.array([heuristic(r["features"], current) for r in rows])
    loo = np.empty(len(y))
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        w, c = _fit(X[keep], y[keep], w0, c0)
        loo[i] = heuristic(dict(zip(names, X[i], strict=True)), _fitted_model(names, w, c, X[keep], prior))
    weights, ceiling = _fit(X, y, w0, c0)
    fitted = _fitted_model(names, weights, ceiling, X, prior)
    residual = np.abs(loo - y)
    previous = fitted_path(home, policy)
    number = int(previous.stem.rsplit("-v", 1)[1]) + 1 if previous else 1
    version = f"fitted-{policy or 'all'}-v{number}"
    stored = {"version": version, "policy": policy, "fitted_at": datetime.now(timezone.utc).isoformat(),
              "n_outcomes": len(y), "ceiling": ceiling, "weights": fitted["weights"],
              "interval_half_width": round(float(np.quantile(residual, 0.9)) + 0.02, 4),
              "seen_badness": fitted["seen"],  # how far each weight speaks
              "previous_version": current["version"], "ridge": RIDGE}
    path = Path(home) / ws.PREDICTOR_DIR / f"{policy or 'all'}-v{number}.json"
    ws.write_text(path, json.dumps(stored, indent=2))
    moved = sorted(((k, float(weights[i] - w0[i])) for i, k in enumerate(names)), key=lambda kv: -abs(kv[1]))
    return {"version": version, "file": str(path), "policy": policy, "n_outcomes": len(y),
            "before": {"version": current["version"], **_score(before, y),
                       "in_sample": current["version"] != "heuristic-1"},  # a fitted model saw these outcomes
            "after_leave_one_out": _score(loo, y), "ceiling": round(ceiling, 4),
            "interval_half_width": stored["interval_half_width"],
            "largest_changes": [{"feature": k, "change": round(v, 4)} for k, v in moved[:6] if abs(v) > 1e-4]}
