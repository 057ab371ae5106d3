"""action_signature: The action trajectory resampled to 32 instants: the feature near-duplicates compare."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.neighbours import SIGNATURE_POINTS as POINTS


@metric(
    name="action_signature",
    version=2,
    analyzer="coverage",
    unit="action units, 32 x D values",
    better="none",
    needs=("action",),
    table="episode_features",
    description=("The action trajectory resampled to 32 evenly spaced instants of the episode and flattened: the "
                 "behavioural feature near-duplicates and coreset selection compare."),
    citation=("fixed-length trajectory resampling for trajectory similarity (e.g. Dynamic Movement Primitive "
              "fitting, Ijspeert et al. 2013)"),
)
def action_signature(f: Frames) -> np.ndarray:
    # Computed in float64, kept and stored as float32: a fingerprint to compare, where 7 digits
    # are plenty, and at 20,000 episodes the 448 values each held 70 MB as float64 through the pass.
    return signature_batch(f).astype(np.float32)


def signature_batch(f: Frames, points: int = POINTS) -> np.ndarray:
    """Per episode: the trajectory linearly interpolated at ``points`` evenly spaced instants of
    its own frame range, flattened point-major ((points * D,) per row of the result)."""
    x, seg, n = f.action, f.seg, f.n
    c = sg.counts(seg, n)
    starts = np.r_[0, np.cumsum(c)[:-1]]
    pos = np.linspace(0.0, 1.0, points)[None, :] * np.maximum(c - 1, 0)[:, None]  # (n, points)
    low = np.floor(pos).astype(np.int64)
    high = np.minimum(low + 1, np.maximum(c - 1, 0)[:, None])
    frac = (pos - low)[:, :, None]
    first, second = starts[:, None] + low, starts[:, None] + high
    if x.shape[0] == 0:
        return np.full((n, points * x.shape[1]), np.nan)
    first, second = np.clip(first, 0, x.shape[0] - 1), np.clip(second, 0, x.shape[0] - 1)
    out = (x[first] * (1 - frac) + x[second] * frac).reshape(n, -1)
    finite = sg.all_finite(x, seg, n)
    out[(c < 2) | ~finite] = np.nan
    return out


def compute_signature(x, points: int = POINTS) -> np.ndarray:
    """The trajectory resampled to ``points`` evenly spaced instants of its own duration, flattened
    (points * D): a fixed-length behavioural fingerprint for comparing episodes."""
    return signature_batch(Frames.one(action=x), points)[0]
