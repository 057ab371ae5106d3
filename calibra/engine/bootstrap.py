"""Dataset-level means with percentile bootstrap intervals, resampled over episodes."""

from __future__ import annotations

from calibra.lazy import np

N_RESAMPLES = 1000
LEVEL = 0.95
SEED = 0
INDEX_VALUES = 2_000_000  # resampling indices drawn at a time (16 MB)
RESAMPLED_VALUES = 250_000  # resampled values in memory at once (2 MB)


def mean_intervals(columns: list[np.ndarray], n_resamples: int = N_RESAMPLES, level: float = LEVEL,
                   seed: int = SEED) -> list[tuple[float, float, float]]:
    """(mean, ci_low, ci_high) of each column (NaN-free, episodes as the resampling unit). Columns
    of one size share their resampling indices (the same draws for every metric defined on as many
    episodes), drawn once, a block at a time, and never all held: at 20,000 episodes they are 160 MB."""
    columns = [np.asarray(c, dtype=float) for c in columns]
    out: list[tuple[float, float, float]] = [(float("nan"),) * 3 for _ in columns]
    means: dict[int, np.ndarray] = {}
    for i, values in enumerate(columns):
        if values.size == 1:
            out[i] = (float(values[0]),) * 3
        elif values.size > 1:
            means[i] = np.empty(n_resamples)
    for n in sorted({columns[i].size for i in means}):
        group = [i for i in means if columns[i].size == n]
        rows = max(1, RESAMPLED_VALUES // n)
        for start, stop, idx in _resamples(n, n_resamples, seed):
            for i in group:
                for first in range(0, stop - start, rows):  # each row's mean alone: the same at any block size
                    last = min(first + rows, stop - start)
                    means[i][start + first: start + last] = columns[i][idx[first: last]].mean(axis=1)
    alpha = (1.0 - level) / 2.0
    for i, resampled in means.items():
        low, high = np.quantile(resampled, [alpha, 1.0 - alpha])
        out[i] = (float(columns[i].mean()), float(low), float(high))
    return out


def _resamples(n: int, n_resamples: int, seed: int):
    """The resampling indices for ``n`` values, (start, stop, indices) a block of resamples at a
    time: the same draws whatever the block size would be, for the same seed and ``n``."""
    rng = np.random.default_rng(seed)
    chunk = max(1, INDEX_VALUES // n)
    for start in range(0, n_resamples, chunk):
        stop = min(n_resamples, start + chunk)
        yield start, stop, rng.integers(0, n, size=(stop - start, n))
