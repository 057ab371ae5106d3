"""Finite differences over measured frame intervals, the base of every motion metric."""

import numpy as np

# A frame slower than this fraction of the episode's 95th-percentile speed is not moving.
MOVING_FRACTION = 0.05


def as_2d(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return x[:, None] if x.ndim == 1 else x


def derivative(x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(dx/dt, times) by first differences over the measured intervals; times are interval midpoints.

    Intervals that are not positive (repeated or reordered timestamps) give NaN rows.
    """
    x, t = as_2d(x), np.asarray(t, dtype=np.float64)
    dt = np.diff(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.diff(x, axis=0) / np.where(dt > 0, dt, np.nan)[:, None]
    return d, (t[1:] + t[:-1]) / 2


def velocity(x, t) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (T-1, D) of positions or commands ``x`` (T, D) sampled at times ``t`` (T,)."""
    return derivative(x, t)


def speed(v: np.ndarray) -> np.ndarray:
    return np.linalg.norm(as_2d(v), axis=1)


def moving_mask(s: np.ndarray) -> np.ndarray:
    """Frames whose speed is at least MOVING_FRACTION of the episode's 95th-percentile speed."""
    finite = s[np.isfinite(s)]
    if finite.size == 0:
        return np.zeros_like(s, dtype=bool)
    p95 = np.percentile(finite, 95)
    return (s >= MOVING_FRACTION * p95) & (p95 > 0)


def sample_times(t, fs, n: int) -> np.ndarray:
    """Timestamps given either explicitly or as a rate."""
    if t is not None:
        return np.asarray(t, dtype=np.float64)
    if fs is None:
        raise ValueError("give the timestamps or the sampling rate fs")
    return np.arange(n) / float(fs)
