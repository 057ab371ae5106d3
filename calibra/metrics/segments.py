"""Segmented arrays: many episodes' frames stacked end to end, with per-episode reductions.

Every metric is written once, over a whole batch of episodes, with numpy operations on the stacked
frames (no Python loop per episode); the public ``compute_*`` functions are the one-episode case.
``seg`` gives each row's episode number (0..E-1, non-decreasing).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from calibra.lazy import np

MAD_TO_SIGMA = 1.4826  # MAD of a normal distribution times this is its standard deviation


@dataclass
class Batch:
    """E episodes: ``t`` (N,) seconds, ``x`` (N, D) vectors, ``seg`` (N,) episode numbers."""

    t: np.ndarray
    x: np.ndarray
    seg: np.ndarray
    n: int  # the number of episodes, E

    @classmethod
    def one(cls, x, t=None) -> Batch:
        x = np.asarray(x, dtype=np.float64)
        x = x[:, None] if x.ndim == 1 else x
        t = np.arange(x.shape[0], dtype=np.float64) if t is None else np.asarray(t, dtype=np.float64)
        return cls(t, x, np.zeros(x.shape[0], dtype=np.int64), 1)

    @classmethod
    def stack(cls, ts: list, xs: list) -> Batch:
        lengths = np.array([len(x) for x in xs], dtype=np.int64)
        seg = np.repeat(np.arange(len(xs)), lengths)
        width = xs[0].shape[1] if xs and xs[0].ndim == 2 else 0
        x = np.concatenate(xs) if xs else np.empty((0, width))
        t = np.concatenate(ts) if ts else np.empty(0)
        return cls(t, x, seg, len(xs))

    @cached_property
    def derivative(self) -> Batch:
        """d x / d t by first differences over the measured intervals, at the interval midpoints
        (computed once, however many metrics ask)."""
        d, td, sd = derivative(self.x, self.t, self.seg)
        return Batch(td, d, sd, self.n)

    @cached_property
    def steps(self) -> tuple[np.ndarray, np.ndarray]:
        """Differences of consecutive rows within each episode, and the episode of each."""
        return diff(self.x, self.seg)


def rows(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """x[mask] along the first axis; np.compress is ten times faster than a boolean index on 2-D."""
    return np.compress(mask, x, axis=0)


def row_norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row (einsum: no temporary of squares per element)."""
    x = x[:, None] if x.ndim == 1 else x
    return np.sqrt(np.einsum("ij,ij->i", x, x))


def per_row(values: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Each row's episode value: ``values[seg]`` along the first axis (np.take: four times faster
    than a fancy index on 2-D)."""
    return np.take(values, seg, axis=0)


def counts(seg: np.ndarray, n: int) -> np.ndarray:
    return np.bincount(seg, minlength=n)


def reduce(ufunc, values: np.ndarray, seg: np.ndarray, n: int, empty=float("nan")) -> np.ndarray:
    """ufunc.reduce of each episode's rows (axis 0); ``empty`` for an episode without rows."""
    shape = (n,) + values.shape[1:]
    if values.shape[0] == 0:
        return np.full(shape, empty, dtype=np.float64)
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
    if (ufunc is np.fmax or ufunc is np.fmin) and values.dtype.kind == "f" and not np.isnan(values).any():
        # Without NaN these are the same extremes, and twice as fast along rows.
        ufunc = np.maximum if ufunc is np.fmax else np.minimum
    reduced = ufunc.reduceat(values, starts, axis=0)
    if starts.size == n:  # every episode has rows (the usual case): no copy into a filled array
        return reduced.astype(np.float64, copy=False)
    out = np.full(shape, empty, dtype=np.float64)
    out[seg[starts]] = reduced
    return out


def total(values, seg, n):
    return reduce(np.add, values, seg, n, empty=0.0)


def mean(values, seg, n):
    c = counts(seg, n).astype(np.float64)
    c = c.reshape((n,) + (1,) * (np.ndim(values) - 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return total(values, seg, n) / c


def all_finite(x: np.ndarray, seg: np.ndarray, n: int) -> np.ndarray:
    """(n,) whether every value of each episode's rows is finite (True for an episode without rows).
    Counted per dimension: reducing every frame along its few dimensions first was twice as slow."""
    finite = np.isfinite(x)
    if finite.all():
        return np.ones(n, dtype=bool)
    finite = finite[:, None] if finite.ndim == 1 else finite
    return (total(finite, seg, n) == counts(seg, n)[:, None]).all(axis=1)


def quantile(values: np.ndarray, seg: np.ndarray, n: int, q: float) -> np.ndarray:
    """Each episode's q-quantile (linear interpolation, as np.percentile) of every column of
    ``values`` (1-D gives (n,), 2-D gives (n, D)); non-finite values are left out; NaN for an
    episode with none.

    The episodes are laid out as rows of an (n, longest, D) block padded with +inf and sorted along
    the frame axis in one call; a few very long episodes among short ones would make that block
    wasteful, and then each episode is sorted on its own.
    """
    one_d = values.ndim == 1
    v = values[:, None] if one_d else values
    c = counts(seg, n)
    longest = int(c.max(initial=0))
    out = np.full((n, v.shape[1]), np.nan)
    if v.shape[0] == 0:
        return out[:, 0] if one_d else out
    if n * longest <= 4 * v.shape[0]:
        starts = np.r_[0, np.cumsum(c)[:-1]]
        # Rows placed by one flat index: half the time of a two-index scatter into the 3-D block.
        block = np.full((n * longest, v.shape[1]), np.inf)
        block[seg * longest + np.arange(v.shape[0]) - per_row(starts, seg)] = np.where(np.isfinite(v), v, np.inf)
        block = block.reshape(n, longest, v.shape[1])
        block.sort(axis=1)
        finite = total(np.isfinite(v).astype(np.int64), seg, n).astype(np.int64)  # (n, D)
        pos = np.maximum(finite - 1, 0) * q
        low = np.floor(pos).astype(np.int64)
        high = np.minimum(low + 1, np.maximum(finite - 1, 0))
        frac = pos - low
        e, d = np.indices(low.shape)
        with np.errstate(invalid="ignore"):
            out = block[e, low, d] * (1 - frac) + block[e, high, d] * frac
        out[finite == 0] = np.nan
    else:
        bounds = np.r_[0, np.cumsum(c)]
        for i in np.flatnonzero(c):
            chunk = v[bounds[i]: bounds[i + 1]]
            for d in range(v.shape[1]):
                col = chunk[:, d][np.isfinite(chunk[:, d])]
                if col.size:
                    out[i, d] = np.quantile(col, q)
    return out[:, 0] if one_d else out


def median(values, seg, n):
    return quantile(values, seg, n, 0.5)


def diff(x: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Differences of consecutive rows within each episode, and the episode of each difference."""
    same = seg[1:] == seg[:-1]
    return rows(x[1:] - x[:-1], same), seg[1:][same]


def derivative(x: np.ndarray, t: np.ndarray, seg: np.ndarray):
    """(dx/dt, midpoint times, episodes) by first differences over the measured intervals;
    non-positive intervals give NaN rows."""
    x = x[:, None] if x.ndim == 1 else x
    same = seg[1:] == seg[:-1]
    dt = (t[1:] - t[:-1])[same]
    with np.errstate(divide="ignore", invalid="ignore"):
        d = rows(x[1:] - x[:-1], same) / np.where(dt > 0, dt, np.nan)[:, None]
    return d, ((t[1:] + t[:-1]) / 2)[same], seg[1:][same]


def first_in_episode(seg: np.ndarray) -> np.ndarray:
    """True on each episode's first row."""
    return np.r_[True, seg[1:] != seg[:-1]] if seg.size else np.zeros(0, dtype=bool)


def gram(x: np.ndarray, seg: np.ndarray, n: int) -> np.ndarray:
    """Each episode's x^T x, (n, D, D), one episode at a time with numpy's own loops (einsum, not
    BLAS): a value then depends on the episode's frames alone, never on which episodes share its
    chunk or on how many threads BLAS runs (a padded batched product differed in the last bit)."""
    c = counts(seg, n)
    bounds = np.r_[0, np.cumsum(c)]
    out = np.zeros((n, x.shape[1], x.shape[1]))
    for i in np.flatnonzero(c):
        part = x[bounds[i]: bounds[i + 1]]
        out[i] = np.einsum("ti,tj->ij", part, part, optimize=False)
    return out
