"""The dataset-level intervals: drawn and averaged a block at a time, equal to the whole-matrix
resampling they replace (an independent reimplementation of it here)."""

import numpy as np
import pytest

from calibra.engine import bootstrap


def _whole_matrix(values, n_resamples=1000, level=0.95, seed=0):
    """Every resampling index drawn in 2M-value chunks and every resample averaged at once."""
    rng = np.random.default_rng(seed)
    chunk = max(1, 2_000_000 // values.size)
    means = np.concatenate([values[rng.integers(0, values.size, size=(min(n_resamples, s + chunk) - s, values.size))]
                            .mean(axis=1) for s in range(0, n_resamples, chunk)])
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return float(values.mean()), float(low), float(high)


@pytest.mark.parametrize("n", [2, 7, 2001, 7777, 20000])  # 7777, 20000: blocks that do not divide a chunk
def test_block_wise_intervals_equal_the_whole_matrix(n):
    rng = np.random.default_rng(n)
    a, b = rng.normal(size=n), rng.exponential(size=n)
    got = bootstrap.mean_intervals([a, rng.normal(size=5), b, np.array([3.0]), np.array([])])
    assert got[0] == _whole_matrix(a) and got[2] == _whole_matrix(b)
    assert got[3] == (3.0, 3.0, 3.0)
    assert all(np.isnan(got[4]))
    assert got[1][1] < got[1][0] < got[1][2]
