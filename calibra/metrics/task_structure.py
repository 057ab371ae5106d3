"""Task structure read from the gripper: how often it closes and opens."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.kinematics import as_2d
from calibra.metrics.segments import Batch

# Hysteresis around the middle of the gripper's range, so sensor noise is not a grasp.
HYSTERESIS = 0.1


def grasp_events_batch(b: Batch, low, high) -> np.ndarray:
    """Per episode, summed over the gripper columns of ``b.x``: side changes of the signal across
    the middle of [low, high] (outside a 10% band), halved and rounded up."""
    g, seg, n = b.x, b.seg, b.n
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    span = np.where(high > low, high - low, np.nan)
    with np.errstate(invalid="ignore"):
        u = (g - low) / span
        side = np.where(u > 0.5 + HYSTERESIS, 1, np.where(u < 0.5 - HYSTERESIS, -1, 0))
    rows = np.arange(g.shape[0])
    start = np.r_[0, np.cumsum(sg.counts(seg, n))][seg]  # each row's episode start
    # Carry the last decided side forward through the undecided band, never across episodes.
    last = np.maximum.accumulate(np.where(side != 0, rows[:, None], -1), axis=0)
    state = np.where(last >= start[:, None], side[np.maximum(last, 0), np.arange(g.shape[1])], 0)
    change = (state[1:] != state[:-1]) & (state[1:] != 0) & (state[:-1] != 0) & (seg[1:] == seg[:-1])[:, None]
    transitions = sg.total(change.astype(float), seg[1:], n) if g.shape[0] > 1 else np.zeros((n, g.shape[1]))
    events = np.floor((transitions + 1) / 2).sum(axis=1)
    events[sg.counts(seg, n) == 0] = np.nan
    return events


def compute_grasp_events(gripper, low=None, high=None) -> int:
    """Close-and-open cycles of the gripper signal(s): side changes across the middle of the
    range [low, high] (the dataset's; the episode's own when not given), halved and rounded up."""
    g = as_2d(gripper)
    low = np.nanmin(g, axis=0) if low is None else np.asarray(low, dtype=np.float64).ravel()
    high = np.nanmax(g, axis=0) if high is None else np.asarray(high, dtype=np.float64).ravel()
    return int(grasp_events_batch(Batch.one(g), low, high)[0])
