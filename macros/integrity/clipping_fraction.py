"""clipping_fraction: Frames where a non-gripper command sits pinned at its episode extreme."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames

# A command sitting at its episode extreme for this many identical frames in a row is pinned.
CLIP_RUN = 3


@metric(
    name="clipping_fraction",
    version=1,
    analyzer="integrity",
    unit="fraction of frames",
    better="lower",
    needs=("action",),
    relative=True,
    negligible=0.02,
    description=("Fraction of frames where a non-gripper action dimension sits at its episode extreme for 3 or more "
                 "identical frames (saturation)."),
    citation="signal clipping detection by flat runs at the extremes (e.g. audio clipping detectors)",
)
def clipping_fraction(f: Frames) -> np.ndarray:
    return clipping_fraction_batch(f, f.gripper_columns())


def clipping_fraction_batch(f: Frames, exclude_dims=()) -> np.ndarray:
    keep = [d for d in range(f.action.shape[1]) if d not in set(exclude_dims)]
    n, seg = f.n, f.seg
    if not keep:
        return f.nan()
    x = f.action[:, keep]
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
    return float(clipping_fraction_batch(Frames.one(action=x), exclude_dims)[0])
