"""implied_dropout_rate: Dropped frames read from the motion, for datasets whose timestamps are synthetic."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames

# An interval whose displacement is within this of k times its neighbours' (k >= 2) implies k - 1
# missing frames.
TOLERANCE = 0.25
# Intervals slower than this fraction of the episode's 95th-percentile displacement are too noisy to
# read a multiple from.
MIN_FRACTION = 0.2


@metric(
    name="implied_dropout_rate",
    version=1,
    analyzer="temporal",
    unit="fraction of frames",
    better="lower",
    needs=("action",),
    negligible=0.005,
    description=("Dropped frames read from the motion: moving intervals whose displacement is within 25% of k>=2 times "
                 "its neighbours' mean imply k-1 missing frames; missing / (frames + missing)."),
    citation=("frame-drop detection from motion discontinuity; for datasets whose timestamps are synthetic "
              "(frame_index / fps)"),
)
def implied_dropout_rate(f: Frames) -> np.ndarray:
    x, seg, n = f.action, f.seg, f.n
    d, sd = f.actions.steps
    d = sg.row_norm(d)
    p95 = sg.quantile(d, sd, n, 0.95)
    triple = sd[:-2] == sd[2:]  # the interval and both neighbours lie in one episode
    neighbours, middle, st = ((d[:-2] + d[2:]) / 2)[triple], d[1:-1][triple], sd[1:-1][triple]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(neighbours > 0, middle / neighbours, 0.0)
    k = np.round(ratio)
    hit = (k >= 2) & (np.abs(ratio - k) <= TOLERANCE) & (middle >= MIN_FRACTION * p95[st])
    missing = sg.total(np.where(hit, k - 1, 0.0), st, n)
    c = sg.counts(seg, n)
    out = missing / np.maximum(c + missing, 1)
    out[~(p95 > 0)] = 0.0
    finite = sg.all_finite(x, seg, n)
    out[(c < 4) | ~finite] = np.nan
    return out


def compute_implied_dropout_rate(x) -> float:
    """Dropped frames read from the motion, for datasets whose timestamps are synthetic.

    A frame dropped from a smooth trajectory leaves an interval whose displacement is about twice
    its neighbours' (k times for k - 1 dropped frames). Counts k - 1 for every moving interval
    whose displacement is within 25% of k >= 2 times the mean of its two neighbours', and returns
    missing / (frames + missing).
    """
    return float(implied_dropout_rate(Frames.one(action=x))[0])
