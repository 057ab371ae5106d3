"""Task structure read from the gripper: how often it closes, and how long it holds."""

import numpy as np

from calibra.metrics.kinematics import as_2d

# Hysteresis around the middle of the gripper's range, so sensor noise is not a grasp.
HYSTERESIS = 0.1


def _gripper_states(g, low: float, high: float) -> np.ndarray:
    """+1 above the upper band, -1 below the lower band, carried forward through the middle."""
    if not high > low:
        return np.zeros(len(g))
    u = (np.asarray(g, dtype=np.float64) - low) / (high - low)
    raw = np.where(u > 0.5 + HYSTERESIS, 1, np.where(u < 0.5 - HYSTERESIS, -1, 0))
    # Carry the last decided side forward through the undecided middle band.
    last = np.maximum.accumulate(np.where(raw != 0, np.arange(raw.size), -1))
    return np.where(last >= 0, raw[np.maximum(last, 0)], 0)


def compute_grasp_events(gripper, low=None, high=None) -> int:
    """Number of times a gripper signal changes from one side of its range to the other and back
    counts as one grasp: transitions / 2, rounded up. Range [low, high] is the dataset's."""
    g = as_2d(gripper)
    events = 0
    for d in range(g.shape[1]):
        column = g[:, d]
        lo = np.nanmin(column) if low is None else np.asarray(low, dtype=np.float64).ravel()[d]
        hi = np.nanmax(column) if high is None else np.asarray(high, dtype=np.float64).ravel()[d]
        s = _gripper_states(column, lo, hi)
        s = s[s != 0]
        transitions = int(np.count_nonzero(np.diff(s)))
        events += (transitions + 1) // 2
    return events
