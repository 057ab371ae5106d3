"""Integrity of the recorded vectors: non-finite values, dead dimensions, frozen or stuck sensors,
commands pinned at their limits."""

import numpy as np

from calibra.metrics.kinematics import MOVING_FRACTION, as_2d, moving_mask, speed

# A command sitting at its episode extreme for this many identical frames in a row is pinned.
CLIP_RUN = 3


def compute_nan_count(x) -> int:
    """Number of NaN or infinite values."""
    return int(np.size(x) - np.count_nonzero(np.isfinite(np.asarray(x, dtype=np.float64))))


def compute_zero_variance_dims(x) -> int:
    """Number of dimensions that never change over the episode."""
    x = as_2d(x)
    return int(np.sum(np.nanmax(x, axis=0) == np.nanmin(x, axis=0))) if x.size else 0


def compute_frozen_state_fraction(action, state) -> float:
    """Fraction of moving frames (by the action) whose whole state vector repeats the previous
    frame's exactly: a sensor stream that stopped updating while the robot was commanded."""
    a, s = as_2d(action), as_2d(state)
    if a.shape[0] < 3:
        return float("nan")
    moving = moving_mask(speed(np.diff(a, axis=0)))
    repeats = np.all(np.diff(s, axis=0) == 0, axis=1)
    return float(np.mean(repeats[moving])) if moving.any() else 0.0


def compute_stuck_joint_fraction(action, state) -> float:
    """For the worst joint: the fraction of frames in which the joint is commanded to move but its
    state does not change at all. Joints are the dimensions action and state share."""
    a, s = as_2d(action), as_2d(state)
    width = min(a.shape[1], s.shape[1])
    if a.shape[0] < 3 or width == 0:
        return float("nan")
    da, ds = np.abs(np.diff(a[:, :width], axis=0)), np.diff(s[:, :width], axis=0)
    worst = 0.0
    for d in range(width):
        p95 = np.percentile(da[:, d], 95)
        if not np.isfinite(p95) or p95 <= 0:
            continue
        commanded = da[:, d] >= MOVING_FRACTION * p95
        if commanded.sum() >= 3:
            worst = max(worst, float(np.mean(ds[commanded, d] == 0)))
    return worst


def compute_clipping_fraction(x, exclude_dims=()) -> float:
    """Fraction of frames in which some dimension (grippers excluded) sits exactly at its episode
    minimum or maximum for CLIP_RUN or more identical frames: a command saturated at its limit."""
    x = as_2d(x)
    keep = [d for d in range(x.shape[1]) if d not in set(exclude_dims)]
    if x.shape[0] < CLIP_RUN or not keep:
        return float("nan")
    x = x[:, keep]
    at_limit = (x == np.nanmax(x, axis=0)) | (x == np.nanmin(x, axis=0))
    at_limit &= (np.nanmax(x, axis=0) > np.nanmin(x, axis=0))  # a dead dimension is not clipping
    # same[i]: frame i repeats frame i-1 at a limit. CLIP_RUN identical frames are CLIP_RUN - 1
    # consecutive such repeats; mark every frame of each window that holds them.
    same = np.zeros_like(at_limit)
    same[1:] = at_limit[1:] & at_limit[:-1] & (x[1:] == x[:-1])
    window = CLIP_RUN - 1
    if same.shape[0] < window:
        return 0.0
    full = np.lib.stride_tricks.sliding_window_view(same, window, axis=0).all(axis=-1)
    pinned = np.zeros_like(at_limit)
    for offset in range(-1, window):  # a window starting at repeat i covers frames i-1 .. i+window-1
        lo = max(0, -offset)
        pinned[lo + offset: lo + offset + full.shape[0] - lo] |= full[lo:]
    return float(np.mean(pinned.any(axis=1)))
