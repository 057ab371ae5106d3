"""Finite differences over measured frame intervals, the base of every motion metric."""

from __future__ import annotations

from calibra.lazy import np
from calibra.metrics import segments as sg

# A frame slower than this fraction of the episode's 95th-percentile speed is not moving.
MOVING_FRACTION = 0.05


def as_2d(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return x[:, None] if x.ndim == 1 else x


def velocity(x, t) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (T-1, D) of positions or commands ``x`` (T, D) sampled at times ``t`` (T,), by first
    differences over the measured intervals, with the interval midpoints as its times."""
    x, t = as_2d(x), np.asarray(t, dtype=np.float64)
    v, tv, _ = sg.derivative(x, t, np.zeros(len(t), dtype=np.int64))
    return v, tv


def speed(v) -> np.ndarray:
    """The norm of each velocity row: (T,) speeds from (T, D) velocities."""
    return sg.row_norm(as_2d(v))


def moving_mask(s: np.ndarray, seg: np.ndarray | None = None, n: int = 1) -> np.ndarray:
    """Rows whose speed is at least MOVING_FRACTION of their episode's 95th-percentile speed."""
    seg = np.zeros(len(s), dtype=np.int64) if seg is None else seg
    p95 = sg.quantile(s, seg, n, 0.95)[seg]
    with np.errstate(invalid="ignore"):
        return (s >= MOVING_FRACTION * p95) & (p95 > 0)
