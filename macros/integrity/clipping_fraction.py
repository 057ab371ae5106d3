"""clipping_fraction: Frames where a moving non-gripper command sits pinned at its limit (the
dataset's range of that dimension; one episode's own extremes where it is alone)."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Constants, Frames

# A command sitting at its episode extreme for this many identical frames in a row is pinned.
CLIP_RUN = 3
# A dimension strictly between its extremes on fewer than this share of an episode's frames is
# parked (an unused joint, a binary or two-valued command), not a moving command that saturates.
MIN_MOVING_SHARE = 0.25


@metric(
    name="clipping_fraction",
    version=2,
    analyzer="integrity",
    unit="fraction of frames",
    better="lower",
    needs=("action",),
    relative=True,
    negligible=0.02,
    description=("Fraction of frames where a moving non-gripper action dimension sits at its limit (its range over "
                 "the dataset) for 3 or more identical frames in mid-episode (saturation). A dimension between its "
                 "extremes on under a quarter of the frames (binary, constant, parked) is not clipping, nor is the "
                 "whole command at rest at an episode's start or end."),
    citation="signal clipping detection by flat runs at the extremes (e.g. audio clipping detectors)",
)
def clipping_fraction(f: Frames) -> np.ndarray:
    return clipping_fraction_batch(f, f.gripper_columns())


def _run_from_start(joined: np.ndarray, first: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """True where a frame and every frame before it in its episode are ``joined`` (a run that
    begins at the episode's first frame)."""
    breaks = ~joined
    total = np.cumsum(breaks, axis=0)
    starts = np.flatnonzero(first)
    before = (total - breaks)[starts]  # breaks counted before each episode's first frame
    return (total - before[np.searchsorted(starts, np.arange(seg.size), side="right") - 1]) == 0


def clipping_fraction_batch(f: Frames, exclude_dims=()) -> np.ndarray:
    keep = [d for d in range(f.action.shape[1]) if d not in set(exclude_dims)]
    n, seg = f.n, f.seg
    if not keep:
        return f.nan()
    x = f.action[:, keep]
    high, low = sg.reduce(np.fmax, x, seg, n), sg.reduce(np.fmin, x, seg, n)
    at_extreme = (x == sg.per_row(high, seg)) | (x == sg.per_row(low, seg))
    # Only a dimension that is mostly between its extremes moves: one that takes two values or fewer
    # (a binary command, a dead joint) or is parked at one value sits "at a limit" without saturating.
    moves = sg.mean((~at_extreme & np.isfinite(x)).astype(float), seg, n) >= MIN_MOVING_SHARE
    # The limit is the dimension's range over the whole dataset where known: every episode's motion
    # turns somewhere (its own extremes), but a saturated command stops where the others do too.
    k = f.constants
    if k.action_high is not None and k.action_low is not None:
        at_limit = (x == np.asarray(k.action_high)[keep]) | (x == np.asarray(k.action_low)[keep])
    else:
        at_limit = at_extreme
    at_limit &= sg.per_row(moves, seg)
    # same[i]: frame i repeats frame i-1 at a limit, in one episode. CLIP_RUN identical frames are
    # CLIP_RUN - 1 consecutive such repeats; every frame of such a window is pinned.
    first = sg.first_in_episode(seg)
    same = np.zeros_like(at_limit)
    same[1:] = at_limit[1:] & at_limit[:-1] & (x[1:] == x[:-1]) & ~first[1:, None]
    window = CLIP_RUN - 1
    pinned = np.zeros_like(at_limit)
    if same.shape[0] >= window:
        # full[i]: repeats i .. i+window-1 all hold (shifted ANDs: a strided window reduction was
        # half the metric's time)
        full = same[: same.shape[0] - window + 1].copy()
        for shift in range(1, window):
            full &= same[shift: same.shape[0] - window + 1 + shift]
        for offset in range(-1, window):  # a window starting at repeat i covers frames i-1 .. i+window-1
            lo = max(0, -offset)
            pinned[lo + offset: lo + offset + full.shape[0] - lo] |= full[lo:]
    # Frames where the whole command stands still from the first frame, or to the last, are the
    # robot at rest before or after the motion, not a command pinned at its limit.
    a = f.action
    still = np.zeros(seg.size, dtype=bool)
    still[1:] = (a[1:] == a[:-1]).all(axis=1) & ~first[1:]
    rest = _run_from_start(still | first, first, seg)
    last_reversed = sg.first_in_episode(seg[::-1])  # each episode's last frame, in reversed order
    still_next = np.r_[still[1:], False]
    rest |= _run_from_start((still_next | last_reversed[::-1])[::-1], last_reversed, seg[::-1])[::-1]
    pinned &= ~rest[:, None]
    out = sg.mean(pinned.any(axis=1).astype(float), seg, n)
    out[sg.counts(seg, n) < CLIP_RUN] = np.nan
    return out


def compute_clipping_fraction(x, exclude_dims=(), low=None, high=None) -> float:
    """Fraction of frames in which some moving dimension (grippers excluded) sits exactly at its
    limit (``low`` / ``high``: the dataset's range of that dimension; the episode's own extremes
    when not given) for CLIP_RUN or more identical frames in mid-episode: a command saturated."""
    x = np.asarray(x, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    limits = Constants() if low is None or high is None else Constants(
        action_low=np.asarray(low, np.float64), action_high=np.asarray(high, np.float64))
    return float(clipping_fraction_batch(Frames.one(action=x, constants=limits), exclude_dims)[0])
