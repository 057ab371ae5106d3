"""Histogram entropy per dimension over a fixed range, shared by the action and state entropies."""

from __future__ import annotations

from calibra.lazy import np
from calibra.metrics import segments as sg
from calibra.metrics.kinematics import as_2d
from calibra.metrics.segments import Batch

BINS = 32


def entropy_batch(b: Batch, low, high, bins: int = BINS) -> np.ndarray:
    """Per episode: mean over the dimensions with a range (high > low) of the Shannon entropy (bits)
    of a ``bins``-bin histogram over [low, high] of that dimension; 0 where no dimension has one.
    One bincount over (episode, dimension, bin) for all."""
    x, seg, n = b.x, b.seg, b.n
    dims = x.shape[1]
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    span = np.where(high > low, high - low, 1.0)
    # In place, one frame-sized array at a time: this is a few passes over every value.
    with np.errstate(invalid="ignore"):
        scaled = x - low
        scaled /= span
        scaled *= bins
        np.floor(scaled, out=scaled)
        inside = x >= low
        inside &= x <= high
    if not (np.isfinite(low).all() and np.isfinite(high).all()):
        inside &= np.isfinite(x)  # finite bounds already leave out NaN and the infinities
    np.nan_to_num(scaled, copy=False)
    key = np.clip(scaled, 0, bins - 1, out=scaled).astype(np.int64)  # the top edge joins the last bin
    key += (seg * (dims * bins))[:, None]
    key += np.arange(dims) * bins  # the bin's place in (episode, dimension, bin)
    kept = key.reshape(-1) if inside.all() else np.compress(inside.reshape(-1), key)
    hist = np.bincount(kept, minlength=n * dims * bins).reshape(n, dims, bins).astype(np.float64)
    totals = hist.sum(axis=2, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = hist / totals
        bits = -np.sum(np.where(p > 0, p * np.log2(np.where(p > 0, p, 1.0)), 0.0), axis=2)
    bits[totals[:, :, 0] == 0] = 0.0
    # A dimension without a range over the dataset (padding, an object never touched) is no part
    # of what the data covers: zero_variance_dims reports it, the mean leaves it out.
    # Summed a dimension at a time: numpy's row means of an (n, k) block change in the last bit
    # with n, and an episode's value must not depend on which episodes share its chunk.
    ranged = np.flatnonzero(high > low)
    total = np.zeros(n)
    for j in ranged:
        total += bits[:, j]
    out = total / len(ranged) if len(ranged) else (np.zeros(n) if dims else np.full(n, np.nan))
    out[sg.counts(seg, n) == 0] = np.nan
    return out


def dataset_range_entropy(values, low, high) -> np.ndarray:
    """entropy_batch of a chunk's ``values`` Batch over the dataset's [low, high] (NaN per
    episode where the ranges are unknown or of another width)."""
    if low is None or len(low) != values.x.shape[1]:
        return np.full(values.n, np.nan)
    return entropy_batch(values, low, high)


def episode_entropy(x, low=None, high=None) -> float:
    """One episode's (T, D) or (T,) values: bits per dimension over [low, high], the episode's own
    range where not given."""
    x = as_2d(x)
    if x.shape[0] == 0:
        return float("nan")
    low = np.nanmin(x, axis=0) if low is None else low
    high = np.nanmax(x, axis=0) if high is None else high
    return float(entropy_batch(Batch.one(x), low, high)[0])
