"""Distances between two distributions from what DuckDB summarised: Wasserstein-1 and
Kolmogorov-Smirnov from quantile functions, KL and coverage from counts in shared bins, and the
energy distance (with a permutation p-value) on bounded samples of whole vectors."""

from __future__ import annotations

from scipy.spatial.distance import cdist

from calibra.lazy import np

EPSILON = 1e-6  # added to every bin's share before KL, so an empty bin is a large cost, not infinite


def wasserstein_from_quantiles(qa: np.ndarray, qb: np.ndarray) -> float:
    """W1 = the integral over p of |Qa(p) - Qb(p)|, on a uniform grid of p (trapezoids)."""
    gap = np.abs(np.asarray(qa) - np.asarray(qb))
    return float(np.trapezoid(gap, dx=1.0 / (len(gap) - 1)))


def ks_from_quantiles(qa: np.ndarray, qb: np.ndarray, probs) -> float:
    """sup_x |Fa(x) - Fb(x)|, each CDF the inverse of its quantile function, over both grids."""
    probs = np.asarray(probs)
    xs = np.union1d(qa, qb)

    def cdf(q):
        lo, hi = q[0], q[-1]
        inside = np.interp(xs, q, probs)
        return np.where(xs < lo, 0.0, np.where(xs >= hi, 1.0, inside))

    return float(np.max(np.abs(cdf(np.asarray(qa)) - cdf(np.asarray(qb))))) if xs.size else 0.0


def kl(counts_a: np.ndarray, counts_b: np.ndarray) -> float:
    """KL(a || b) in nats on shared bins, each share smoothed by EPSILON."""
    pa_ = counts_a / max(counts_a.sum(), 1) + EPSILON
    pb_ = counts_b / max(counts_b.sum(), 1) + EPSILON
    pa_, pb_ = pa_ / pa_.sum(), pb_ / pb_.sum()
    return float(np.sum(pa_ * np.log(pa_ / pb_)))


def coverage(covering: np.ndarray, covered: np.ndarray) -> float | None:
    """Share of ``covered``'s occupied bins that ``covering`` occupies too."""
    occupied = covered > 0
    return float((covering[occupied] > 0).mean()) if occupied.any() else None


def energy_test(x: np.ndarray, y: np.ndarray, permutations: int = 200, seed: int = 0) -> dict:
    """Energy distance between samples of vectors (Székely & Rizzo 2013), its normalised form
    H = E / (2 E|X-Y|) in [0, 1], and a permutation p-value."""
    if len(x) < 2 or len(y) < 2:
        return {"energy": None, "h": None, "p_value": None, "n": [len(x), len(y)]}
    pooled = np.vstack([x, y])
    d = cdist(pooled, pooled)
    n, m = len(x), len(y)

    def stat(z: np.ndarray):
        # z marks the first sample; the three mean distances from two matrix-vector products
        dz = d @ z
        xx = z @ dz
        xy = (1 - z) @ dz
        yy = d.sum() - xx - 2 * xy
        between = xy / (n * m)
        return 2 * between - xx / (n * n) - yy / (m * m), between

    labels = np.r_[np.ones(n), np.zeros(m)]
    observed, between = stat(labels)
    rng = np.random.default_rng(seed)
    beaten = sum(stat(rng.permutation(labels))[0] >= observed - 1e-12 for _ in range(permutations))
    energy = float(observed) if observed > 1e-12 else 0.0  # rounding of identical samples is 0
    return {"energy": energy, "h": float(energy / (2 * between)) if between > 0 else 0.0,
            "p_value": float((beaten + 1) / (permutations + 1)), "n": [n, m]}
