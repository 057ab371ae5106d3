"""sim2real: how far a simulated dataset sits from a real one, component by component, and how
aligned they are overall (the Pre-training Alignment Index, 0-100%).

Components, each a score in [0, 1] (1: no gap) and a level:
- action / state distribution: 1 - the mean Kolmogorov-Smirnov distance over shared dimensions
  (W1, in units of the real dimension's standard deviation, and KL(sim || real) on shared bins
  are reported beside it);
- coverage: the share of the real dataset's occupied action bins the sim occupies too;
- joint: 1 - sqrt(H), H the normalised energy distance of whole action vectors (standardised by
  the real's spread) on bounded samples, with a permutation p-value;
- smoothness: ldlj and jerk_spike_rate means, exp(-|gap| / scale);
- frequency and episode length: the smaller over the larger;
- dynamics: a linear next-state model fitted on each side's training episodes (each side
  standardised by its own spread). `ratio` is the sim model's error on held-out real episodes
  over its error on held-out sim ones; the score reads `cross_ratio`, how much worse each model
  predicts the other domain than that domain's own model does (geometric mean of the two):
  1 / (1 + ln cross_ratio).
"""

from __future__ import annotations

import math

from calibra.dataset import Dataset
from calibra.engine import catalog
from calibra.errors import BadInput
from calibra.exit_codes import ExitCode
from calibra.lazy import np
from calibra.reports import distances, two_datasets
from calibra.reports.query import fetch_rows

SIDES = ("sim", "real")
# Each component's weight in the PAI (renormalised over the components that could be measured).
WEIGHTS = {"action_distribution": 0.2, "state_distribution": 0.1, "coverage": 0.15, "joint": 0.1,
           "smoothness": 0.15, "frequency": 0.1, "episode_length": 0.05, "dynamics": 0.15}
# A smoothness gap of this size costs 1/e of the component (LDLJ is log-dimensionless; spike rates a fraction).
SMOOTHNESS_SCALE = {"ldlj": 5.0, "jerk_spike_rate": 0.05}
# score >= the first: LOW; >= the second: MEDIUM; >= the third: HIGH; else CRITICAL (PAI alike, in %).
LEVELS = (("LOW", 0.85), ("MEDIUM", 0.65), ("HIGH", 0.40), ("CRITICAL", 0.0))
EXIT = {"LOW": ExitCode.OK, "MEDIUM": ExitCode.OK, "HIGH": ExitCode.WARN, "CRITICAL": ExitCode.FAIL}
RIDGE = 1e-3
HELD_OUT = 5  # episodes whose index is 0 mod this are held out of the dynamics fit, on both sides


def level(score: float) -> str:
    return next(name for name, floor in LEVELS if score >= floor - 1e-12)


def _dimension_rows(con, sim: Dataset, real: Dataset, role: str) -> tuple[list[dict], two_datasets.Matching]:
    m = two_datasets.match(sim.info, real.info, role, strict_names=True)
    if not m.pairs:
        return [], m
    a, b = two_datasets.summaries(con, "sim", role), two_datasets.summaries(con, "real", role)
    pairs = [(i, j, name) for i, j, name in m.pairs if i in a and j in b]
    lows = [min(a[i]["lo"], b[j]["lo"]) for i, j, _ in pairs]
    highs = [max(a[i]["hi"], b[j]["hi"]) for i, j, _ in pairs]
    ca = two_datasets.bin_counts(con, "sim", role, [i for i, _, _ in pairs], lows, highs)
    cb = two_datasets.bin_counts(con, "real", role, [j for _, j, _ in pairs], lows, highs)
    rows = []
    for (i, j, name) in pairs:
        scale = b[j]["std"] or a[i]["std"] or 1.0
        w1 = distances.wasserstein_from_quantiles(a[i]["q"], b[j]["q"])
        rows.append({"dimension": name, "sim": i, "real": j, "w1": w1, "w1_in_real_std": w1 / scale,
                     "ks": distances.ks_from_quantiles(a[i]["q"], b[j]["q"], two_datasets.PROBS),
                     "kl_sim_real": distances.kl(ca[i], cb[j]), "coverage": distances.coverage(ca[i], cb[j]),
                     "sim_mean": a[i]["mean"], "real_mean": b[j]["mean"], "sim_std": a[i]["std"],
                     "real_std": b[j]["std"]})
    return rows, m


def _joint(con, sim: Dataset, real: Dataset, action_rows: list[dict]) -> dict:
    sa = two_datasets.sample_frames(con, "sim", sim.info["n_frames"], False)["action"]
    ra = two_datasets.sample_frames(con, "real", real.info["n_frames"], False)["action"]
    if not action_rows or sa.size == 0 or ra.size == 0:
        return {"energy": None, "h": None, "p_value": None}
    si, ri = [r["sim"] for r in action_rows], [r["real"] for r in action_rows]
    scale = np.array([r["real_std"] or r["sim_std"] or 1.0 for r in action_rows])
    return distances.energy_test(sa[:, si] / scale, ra[:, ri] / scale)


def _fit(s, a, change):
    x = np.hstack([s, a, np.ones((len(s), 1))])
    return np.linalg.solve(x.T @ x + RIDGE * np.eye(x.shape[1]), x.T @ change)


def _error(w, s, a, change):
    x = np.hstack([s, a, np.ones((len(s), 1))])
    return float(((x @ w - change) ** 2).mean()) if len(s) else float("nan")


def _standardised(rows: dict, train: np.ndarray, si: list[int], ai: list[int]):
    """A side's (state, action, next-state change), each standardised by that side's own training
    rows: a constant offset or a scale between the domains is the distributions' gap, not the
    dynamics' (and per-dataset normalisation is what training does)."""
    s, a, n = rows["state"][:, si], rows["action"][:, ai], rows["next_state"][:, si]
    ds = n - s
    mean_s, std_s = s[train].mean(0), s[train].std(0) + 1e-9
    mean_a, std_a = a[train].mean(0), a[train].std(0) + 1e-9
    mean_d, std_d = ds[train].mean(0), ds[train].std(0) + 1e-9
    return (s - mean_s) / std_s, (a - mean_a) / std_a, (ds - mean_d) / std_d


def _dynamics(con, sim: Dataset, real: Dataset, m_s: two_datasets.Matching, m_a: two_datasets.Matching) -> dict:
    """A linear next-state model fitted on sim's training episodes, its error on held-out real
    episodes against its error on held-out sim episodes (each side standardised by its own spread)."""
    if not m_s.pairs or not m_a.pairs:
        return {"ratio": None, "why": "the two share no state or no action dimension"}
    ts, tr = (two_datasets.sample_transitions(con, side, ds.info["n_frames"]) for side, ds in
              zip(SIDES, (sim, real), strict=True))
    if ts is None or tr is None:
        return {"ratio": None, "why": "a side has no state"}
    train_s, train_r = ts["episode_index"] % HELD_OUT != 0, tr["episode_index"] % HELD_OUT != 0
    if train_s.sum() < 10 or (~train_s).sum() < 2 or (~train_r).sum() < 2 or train_r.sum() < 2:
        return {"ratio": None, "why": "too few transitions to hold episodes out"}
    s, a, d = _standardised(ts, train_s, [p[0] for p in m_s.pairs], [p[0] for p in m_a.pairs])
    rs, ra, rd = _standardised(tr, train_r, [p[1] for p in m_s.pairs], [p[1] for p in m_a.pairs])
    w_sim, w_real = _fit(s[train_s], a[train_s], d[train_s]), _fit(rs[train_r], ra[train_r], rd[train_r])
    held_s, held_r = (s[~train_s], a[~train_s], d[~train_s]), (rs[~train_r], ra[~train_r], rd[~train_r])
    err = {"sim_on_sim": _error(w_sim, *held_s), "sim_on_real": _error(w_sim, *held_r),
           "real_on_real": _error(w_real, *held_r), "real_on_sim": _error(w_real, *held_s)}

    def over(a_, b_):
        return a_ / b_ if b_ > 0 else (1.0 if a_ == 0 else float("inf"))

    # Each domain's own model predicts it best; how much worse the other's does, both ways
    # (geometric mean): 1 where the two obey one dynamics, whichever side is the harder to predict.
    cross = math.sqrt(over(err["sim_on_real"], err["real_on_real"]) * over(err["real_on_sim"], err["sim_on_sim"]))
    return {"ratio": over(err["sim_on_real"], err["sim_on_sim"]), "cross_ratio": cross, "errors": err,
            "transitions": [int(train_s.sum()), int((~train_s).sum()), int(train_r.sum()), int((~train_r).sum())]}


def _dynamics_score(cross: float | None) -> float | None:
    """1 / (1 + ln cross): 1 where one model serves both domains as well as each one's own."""
    if cross is None:
        return None
    if not math.isfinite(cross):
        return 0.0
    return 1 / (1 + math.log(max(cross, 1.0)))


def _ratio_score(a, b) -> float | None:
    if not a or not b:
        return None
    return min(a, b) / max(a, b)


def compare(sim: Dataset, real: Dataset) -> dict:
    """The sim2real report of two open datasets, as plain data (what `calibra sim2real --json` prints)."""
    con = two_datasets.connect(sim, real, SIDES)
    try:
        action_rows, action_match = _dimension_rows(con, sim, real, "action")
        state_rows, state_match = _dimension_rows(con, sim, real, "state")
        if not action_rows and not state_rows:
            unmatched = f"action: {action_match.as_dict()['unmatched']}, state: {state_match.as_dict()['unmatched']}"
            raise BadInput(sim.info["source"], f"shares no action or state dimension with {real.info['source']} "
                                               f"({unmatched})")
        joint = _joint(con, sim, real, action_rows)
        dynamics = _dynamics(con, sim, real, state_match, action_match)
    finally:
        con.close()
    action_match, state_match = action_match.as_dict(), state_match.as_dict()
    ms, mr = two_datasets.metric_means(sim), two_datasets.metric_means(real)
    smooth = {}
    for metric, scale in SMOOTHNESS_SCALE.items():
        a, b = (ms.get(metric) or {}).get("mean"), (mr.get(metric) or {}).get("mean")
        if a is not None and b is not None:
            smooth[metric] = {"sim": ms[metric], "real": mr[metric], "gap": a - b,
                              "score": math.exp(-abs(a - b) / scale)}
    rate_s, rate_r = two_datasets.rate(sim), two_datasets.rate(real)
    len_s, len_r = two_datasets.median_length(sim), two_datasets.median_length(real)
    scores = {
        "action_distribution": 1 - float(np.mean([r["ks"] for r in action_rows])) if action_rows else None,
        "state_distribution": 1 - float(np.mean([r["ks"] for r in state_rows])) if state_rows else None,
        "coverage": (float(np.mean([r["coverage"] for r in action_rows if r["coverage"] is not None]))
                     if any(r["coverage"] is not None for r in action_rows) else None),
        "joint": 1 - math.sqrt(joint["h"]) if joint.get("h") is not None else None,
        "smoothness": float(np.mean([v["score"] for v in smooth.values()])) if smooth else None,
        "frequency": _ratio_score(rate_s, rate_r),
        "episode_length": _ratio_score(len_s, len_r),
        "dynamics": _dynamics_score(dynamics.get("cross_ratio")),
    }
    measured = {k: v for k, v in scores.items() if v is not None}
    weight = sum(WEIGHTS[k] for k in measured)
    pai = 100 * sum(WEIGHTS[k] * v for k, v in measured.items()) / weight if weight else 0.0
    risk = level(pai / 100)
    components = {k: {"score": v, "level": level(v) if v is not None else "unmeasured", "weight": WEIGHTS[k]}
                  for k, v in scores.items()}
    coverage = scores["coverage"]
    return {
        "sim": sim.info["source"], "real": real.info["source"],
        "risk": risk, "exit_code": int(EXIT[risk]), "pai": pai,
        "components": components,
        "summary": (f"sim covers {coverage:.0%} of the real action space" if coverage is not None else None),
        "dimensions": {"action": action_rows, "state": state_rows},
        "matching": {"action": action_match, "state": state_match},
        "joint": joint, "dynamics": dynamics, "smoothness": smooth,
        "frequency": {"sim": rate_s, "real": rate_r}, "episode_length": {"sim": len_s, "real": len_r},
        "recommendations": _recommendations(components, action_match, state_match),
        "notes": two_datasets.rate_notes(sim, "sim") + two_datasets.rate_notes(real, "real"),
        "sample_sizes": {"joint_frames": two_datasets.SAMPLE_FRAMES,
                         "dynamics_transitions": two_datasets.SAMPLE_TRANSITIONS},
    }


ADVICE = {
    "action_distribution": "the action distributions differ: calibrate the sim's controller or action scaling "
                           "(see the dimensions with the largest KS)",
    "state_distribution": "the state distributions differ: check the sim's initial-state and object randomisation",
    "coverage": "the sim does not reach part of the real action space: widen the sim's task randomisation",
    "joint": "whole action vectors differ beyond their marginals: correlations between joints differ",
    "smoothness": "the motion is smoother or jerkier in sim: match the teleoperation filter or add actuator noise",
    "frequency": "the control rates differ: resample one side to the other's rate before training",
    "episode_length": "the episodes are of different lengths: match the task horizon or the success cut-off",
    "dynamics": "sim's dynamics do not predict the real transitions: identify the real system's parameters "
                "(latency, friction, gains)",
}


def _recommendations(components: dict, action_match: dict, state_match: dict) -> list[str]:
    out = [ADVICE[k] + f" ({c['level']})" for k, c in sorted(components.items(), key=lambda kv: kv[1]["score"] or 1)
           if c["score"] is not None and c["level"] in ("HIGH", "CRITICAL", "MEDIUM")]
    for role, m in (("action", action_match), ("state", state_match)):
        if m["unmatched"]["a"] or m["unmatched"]["b"]:
            out.append(f"{role} dimensions without a counterpart: sim {m['unmatched']['a'] or 'none'}, "
                       f"real {m['unmatched']['b'] or 'none'} (compared by {m['by']})")
    if out:
        out.append("keep the sim episodes nearest the real distribution: calibra sim2real SIM REAL --select-nearest K")
    return out


def nearest_episodes(sim: Dataset, real: Dataset, k: int) -> list[dict]:
    """The ``k`` sim episodes whose mean action sits nearest the real's (in the real's standard deviations)."""
    con = two_datasets.connect(sim, real, SIDES)
    try:
        rows = fetch_rows(con, catalog.render("two_datasets/episode_action_means", side="sim"))
        real_summary = two_datasets.summaries(con, "real", "action")
        pairs = two_datasets.match(sim.info, real.info, "action", strict_names=True).pairs
    finally:
        con.close()
    centre = np.array([real_summary[j]["mean"] for _, j, _ in pairs])
    spread = np.array([real_summary[j]["std"] or 1.0 for _, j, _ in pairs])
    scored = []
    for r in rows:
        mean = np.array([r["mean_action"][i] if r["mean_action"][i] is not None else np.nan for i, _, _ in pairs])
        scored.append({"episode_index": int(r["episode_index"]),
                       "distance": float(np.sqrt(np.nanmean(((mean - centre) / spread) ** 2)))})
    scored.sort(key=lambda e: (e["distance"], e["episode_index"]))
    return scored[:k]
