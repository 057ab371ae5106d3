"""zero_variance_dims: Action dimensions that never change during the episode."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames


@metric(
    name="zero_variance_dims",
    version=1,
    analyzer="integrity",
    unit="dimensions",
    better="lower",
    needs=("action",),
    negligible=0.5,
    description="Number of action dimensions that never change during the episode (dead or unused joints).",
    citation="constant-feature check, e.g. scikit-learn VarianceThreshold(0)",
)
def zero_variance_dims(f: Frames) -> np.ndarray:
    high, low = sg.reduce(np.fmax, f.action, f.seg, f.n), sg.reduce(np.fmin, f.action, f.seg, f.n)
    out = np.sum(high == low, axis=1).astype(float)
    out[sg.counts(f.seg, f.n) == 0] = np.nan
    return out


def compute_zero_variance_dims(x) -> int:
    """Number of dimensions that never change over the episode."""
    return int(zero_variance_dims(Frames.one(action=x))[0])
