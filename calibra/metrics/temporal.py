"""Timing from the clock (jitter, dropout) and from the motion itself (implied dropout, lag, idling)."""

import numpy as np

from calibra.metrics.kinematics import as_2d, moving_mask, speed, velocity

# An interval whose displacement is within this of k times its neighbours' (k >= 2) implies k - 1
# missing frames.
IMPLIED_TOLERANCE = 0.25
# Intervals slower than this fraction of the episode's 95th-percentile displacement are too noisy to
# read a multiple from.
IMPLIED_MIN_FRACTION = 0.2
MAX_LAG_S = 1.0


def compute_jitter_cv(timestamps) -> float:
    """Sample std / mean of the frame intervals."""
    dt = np.diff(np.asarray(timestamps, dtype=np.float64))
    if dt.size < 2 or dt.mean() == 0:
        return float("nan")
    return float(dt.std(ddof=1) / dt.mean())


def compute_dropout_rate(timestamps, fps: float) -> float:
    """Estimated missing frames / (frames + missing), missing = sum of max(0, round(dt * fps) - 1)."""
    ratio = np.diff(np.asarray(timestamps, dtype=np.float64)) * fps
    rounded = np.sign(ratio) * np.floor(np.abs(ratio) + 0.5)  # halves away from zero, as SQL rounds
    missing = np.maximum(rounded - 1, 0).sum()
    return float(missing / (len(timestamps) + missing))


def compute_implied_dropout_rate(x) -> float:
    """Dropped frames read from the motion, for datasets whose timestamps are synthetic.

    A frame dropped from a smooth trajectory leaves an interval whose displacement is about twice
    its neighbours' (k times for k - 1 dropped frames). Counts k - 1 for every moving interval
    whose displacement is within 25% of k >= 2 times the mean of its two neighbours', and returns
    missing / (frames + missing).
    """
    x = as_2d(x)
    if x.shape[0] < 4 or not np.all(np.isfinite(x)):
        return float("nan")
    d = np.linalg.norm(np.diff(x, axis=0), axis=1)
    p95 = np.percentile(d, 95)
    if p95 <= 0:
        return 0.0
    neighbours = (d[:-2] + d[2:]) / 2
    middle = d[1:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(neighbours > 0, middle / neighbours, 0.0)
    k = np.round(ratio)
    hit = (k >= 2) & (np.abs(ratio - k) <= IMPLIED_TOLERANCE) & (middle >= IMPLIED_MIN_FRACTION * p95)
    missing = float(np.sum(k[hit] - 1))
    return missing / (x.shape[0] + missing)


def compute_static_fraction(x, timestamps) -> float:
    """Fraction of frames slower than 5% of the episode's 95th-percentile speed (idling)."""
    v, _ = velocity(x, timestamps)
    s = speed(v)
    finite = np.isfinite(s)
    if finite.sum() < 2:
        return float("nan")
    return float(1.0 - moving_mask(s[finite]).mean())


def compute_action_obs_lag(action, state, fps: float, max_lag_s: float = MAX_LAG_S) -> float:
    """Frames by which the state's velocity trails the action's: the lag in [0, fps * max_lag_s]
    maximising their cross-correlation, summed over the dimensions both share (z-scored)."""
    a, s = as_2d(action), as_2d(state)
    width = min(a.shape[1], s.shape[1])
    if a.shape[0] < 8 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(s))):
        return float("nan")
    va, vs = np.diff(a[:, :width], axis=0), np.diff(s[:, :width], axis=0)
    keep = (va.std(axis=0) > 0) & (vs.std(axis=0) > 0)
    if not keep.any():
        return float("nan")
    va = (va[:, keep] - va[:, keep].mean(0)) / va[:, keep].std(0)
    vs = (vs[:, keep] - vs[:, keep].mean(0)) / vs[:, keep].std(0)
    n = va.shape[0]
    max_lag = int(min(round(fps * max_lag_s), n // 2))
    scores = [np.sum(va[: n - k] * vs[k:]) / (n - k) for k in range(max_lag + 1)]
    return float(np.argmax(scores))
