"""Integrity of the recorded vectors: non-finite values, dead dimensions, frozen or stuck sensors,
commands pinned at their limits."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.kinematics import MOVING_FRACTION, as_2d, moving_mask, speed
from calibra.metrics.segments import Batch

# A command sitting at its episode extreme for this many identical frames in a row is pinned.
CLIP_RUN = 3


def compute_nan_count(x) -> int:
    """Number of NaN or infinite values (the nan_count macro, per vector)."""
    return int(np.size(x) - np.count_nonzero(np.isfinite(np.asarray(x, dtype=np.float64))))


def zero_variance_dims_batch(b: Batch) -> np.ndarray:
    high, low = sg.reduce(np.fmax, b.x, b.seg, b.n), sg.reduce(np.fmin, b.x, b.seg, b.n)
    out = np.sum(high == low, axis=1).astype(float)
    out[sg.counts(b.seg, b.n) == 0] = np.nan
    return out


def compute_zero_variance_dims(x) -> int:
    """Number of dimensions that never change over the episode."""
    return int(zero_variance_dims_batch(Batch.one(x))[0])


def dim_static_fraction_batch(b: Batch) -> np.ndarray:
    """Per episode and dimension: the share of frame-to-frame steps where the value does not change
    ((E, D); NaN for an episode of one frame)."""
    x, seg, n = b.x, b.seg, b.n
    step = np.zeros(x.shape[0], dtype=bool)
    step[1:] = seg[1:] == seg[:-1]
    same = np.zeros(x.shape, dtype=np.float64)
    same[1:] = (x[1:] == x[:-1]) & step[1:, None]
    steps = sg.reduce(np.add, step.astype(np.float64), seg, n, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sg.reduce(np.add, same, seg, n, 0.0) / steps[:, None]


def compute_dim_static_fraction(x) -> np.ndarray:
    """The share of steps on which each dimension keeps its value: near 1, an unused degree of
    freedom or a stuck actuator."""
    return dim_static_fraction_batch(Batch.one(x))[0]


def frozen_state_fraction_batch(actions: Batch, states: np.ndarray) -> np.ndarray:
    da, sd = sg.diff(actions.x, actions.seg)
    ds, _ = sg.diff(states, actions.seg)
    moving = moving_mask(speed(da), sd, actions.n)
    repeats = np.all(ds == 0, axis=1) & moving
    n_moving = sg.total(moving.astype(float), sd, actions.n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n_moving > 0, sg.total(repeats.astype(float), sd, actions.n) / n_moving, 0.0)
    out[sg.counts(actions.seg, actions.n) < 3] = np.nan
    return out


def compute_frozen_state_fraction(action, state) -> float:
    """Fraction of moving frames (by the action) whose whole state vector repeats the previous
    frame's exactly: a sensor stream that stopped updating while the robot was commanded."""
    return float(frozen_state_fraction_batch(Batch.one(action), as_2d(state))[0])


def stuck_joint_fraction_batch(actions: Batch, states: np.ndarray) -> np.ndarray:
    if actions.x.shape[1] != states.shape[1]:
        return np.full(actions.n, np.nan)  # other widths: action and state dimensions do not correspond
    n = actions.n
    da, sd = sg.diff(actions.x, actions.seg)
    ds, _ = sg.diff(states, actions.seg)
    da = np.abs(da)
    p95 = sg.quantile(da, sd, n, 0.95)  # (n, D)
    with np.errstate(invalid="ignore"):
        commanded = (da >= MOVING_FRACTION * p95[sd]) & (p95[sd] > 0)
    still = ds == 0
    per_joint = np.zeros((n, da.shape[1]))
    first = sg.first_in_episode(sd)
    for d in range(da.shape[1]):  # joints, not episodes: D is small
        # Runs of an unchanging state, broken by any change and by every episode start.
        run = np.cumsum(~still[:, d] | first)
        weight = (commanded[:, d] & still[:, d]).astype(float)
        in_run = np.bincount(run, weights=weight)
        run_seg = np.zeros(run[-1] + 1 if run.size else 0, dtype=np.int64)
        run_seg[run] = sd
        longest = sg.reduce(np.maximum, in_run[1:], run_seg[1:], n, 0.0) if run.size else np.zeros(n)
        total = sg.total(commanded[:, d].astype(float), sd, n)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_joint[:, d] = np.where(total >= 3, longest / total, 0.0)
    out = per_joint.max(axis=1, initial=0.0)
    out[sg.counts(actions.seg, n) < 3] = np.nan
    return out


def compute_stuck_joint_fraction(action, state) -> float:
    """For the worst joint: the share of the frames it is commanded to move (|da| >= 5% of its
    95th percentile) that fall in its longest run of a state that does not change at all. A joint
    that stopped responding is one long run (about 0.7 when it sticks 30% into the episode); a
    coarse encoder that moves now and then is many short runs. NaN when action and state differ
    in width: their dimensions then do not correspond."""
    return float(stuck_joint_fraction_batch(Batch.one(action), as_2d(state))[0])


def clipping_fraction_batch(b: Batch, exclude_dims=()) -> np.ndarray:
    keep = [d for d in range(b.x.shape[1]) if d not in set(exclude_dims)]
    n, seg = b.n, b.seg
    if not keep:
        return np.full(n, np.nan)
    x = b.x[:, keep]
    high, low = sg.reduce(np.fmax, x, seg, n), sg.reduce(np.fmin, x, seg, n)
    at_limit = ((x == high[seg]) | (x == low[seg])) & (high[seg] > low[seg])  # a dead dimension is not clipping
    # same[i]: frame i repeats frame i-1 at a limit, in one episode. CLIP_RUN identical frames are
    # CLIP_RUN - 1 consecutive such repeats; every frame of such a window is pinned.
    same = np.zeros_like(at_limit)
    same[1:] = at_limit[1:] & at_limit[:-1] & (x[1:] == x[:-1]) & (seg[1:] == seg[:-1])[:, None]
    window = CLIP_RUN - 1
    pinned = np.zeros_like(at_limit)
    if same.shape[0] >= window:
        full = np.lib.stride_tricks.sliding_window_view(same, window, axis=0).all(axis=-1)
        for offset in range(-1, window):  # a window starting at repeat i covers frames i-1 .. i+window-1
            lo = max(0, -offset)
            pinned[lo + offset: lo + offset + full.shape[0] - lo] |= full[lo:]
    out = sg.mean(pinned.any(axis=1).astype(float), seg, n)
    out[sg.counts(seg, n) < CLIP_RUN] = np.nan
    return out


def compute_clipping_fraction(x, exclude_dims=()) -> float:
    """Fraction of frames in which some dimension (grippers excluded) sits exactly at its episode
    minimum or maximum for CLIP_RUN or more identical frames: a command saturated at its limit."""
    return float(clipping_fraction_batch(Batch.one(x), exclude_dims)[0])
