"""Dataset-level means with percentile bootstrap intervals, resampled over episodes."""

import functools

import numpy as np

N_RESAMPLES = 1000
LEVEL = 0.95
SEED = 0
RESAMPLED_VALUES = 250_000  # resampled values in memory at once (2 MB)


def mean_interval(values: np.ndarray, n_resamples: int = N_RESAMPLES, level: float = LEVEL,
                  seed: int = SEED) -> tuple[float, float, float]:
    """(mean, ci_low, ci_high) of ``values``; NaN-free input, episodes as the resampling unit."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(values.mean())
    if values.size == 1:
        return mean, mean, mean
    means = np.empty(n_resamples)
    rows = max(1, RESAMPLED_VALUES // values.size)
    for start, stop, idx in _resamples(values.size, n_resamples, seed):
        for first in range(0, stop - start, rows):  # each row's mean alone: the same at any block size
            means[start + first: start + first + rows] = values[idx[first: first + rows]].mean(axis=1)
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return mean, float(low), float(high)


@functools.lru_cache(maxsize=4)
def _resamples(n: int, n_resamples: int, seed: int) -> tuple:
    """The resampling indices for ``n`` values: the same for every metric defined on as many
    episodes (so they are drawn once per audit, not once per metric). Chunks keep each index
    matrix small for datasets of many thousands of episodes."""
    rng = np.random.default_rng(seed)
    chunk = max(1, 2_000_000 // n)
    out = []
    for start in range(0, n_resamples, chunk):
        stop = min(n_resamples, start + chunk)
        out.append((start, stop, rng.integers(0, n, size=(stop - start, n))))
    return tuple(out)
