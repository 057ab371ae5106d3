"""grasp_events: Close-and-open cycles of the gripper."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import as_2d

# Hysteresis around the middle of the gripper's range, so sensor noise is not a grasp.
HYSTERESIS = 0.1


@metric(
    name="grasp_events",
    version=1,
    analyzer="task_structure",
    unit="events",
    better="none",
    needs=("action",),
    relative=True,
    negligible=0.5,
    description=("Close-and-open cycles of the gripper dimensions: side changes of the signal across the middle of its "
                 "dataset range (10% hysteresis) / 2, rounded up. NULL without a gripper."),
    citation="grasp segmentation from gripper aperture (e.g. MimicGen subtask boundaries, Mandlekar et al. 2023)",
)
def grasp_events(f: Frames) -> np.ndarray:
    cols = f.gripper_columns()
    low = f.constants.action_low
    if not cols or low is None or len(low) != f.action.shape[1]:
        return f.nan()
    return grasp_events_batch(f.action[:, cols], f.seg, f.n, np.asarray(low)[cols],
                              np.asarray(f.constants.action_high)[cols])


def grasp_events_batch(g: np.ndarray, seg: np.ndarray, n: int, low, high) -> np.ndarray:
    """Per episode, summed over the gripper columns ``g``: side changes of the signal across the
    middle of [low, high] (outside a 10% band), halved and rounded up."""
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
    return int(grasp_events_batch(g, np.zeros(len(g), dtype=np.int64), 1, low, high)[0])
