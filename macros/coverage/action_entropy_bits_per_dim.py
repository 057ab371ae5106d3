"""action_entropy_bits_per_dim: Histogram entropy of the action per dimension over the dataset's range."""

import numpy as np

from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.histogram import entropy_batch


@metric(
    name="action_entropy_bits_per_dim",
    version=1,
    analyzer="coverage",
    unit="bits",
    better="higher",
    needs=("action",),
    relative=True,
    negligible=0.1,
    description=("Shannon entropy of a 32-bin histogram per action dimension over the dataset's range of that "
                 "dimension, averaged over dimensions (0 to 5 bits)."),
    citation="Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)",
)
def action_entropy_bits_per_dim(f: Frames) -> np.ndarray:
    low, high = f.constants.action_low, f.constants.action_high
    if low is None or len(low) != f.action.shape[1]:
        return f.nan()
    return entropy_batch(f.actions, low, high)


def compute_action_entropy(x, low=None, high=None) -> float:
    """Shannon entropy in bits of a 32-bin histogram per dimension over [low, high] (the dataset's
    range of that dimension; the episode's own when not given), averaged over dimensions. A
    dimension with no range has zero entropy. At most log2(32) = 5 bits."""
    x = np.asarray(x, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    if x.shape[0] == 0:
        return float("nan")
    low = np.nanmin(x, axis=0) if low is None else low
    high = np.nanmax(x, axis=0) if high is None else high
    return float(entropy_batch(Frames.one(action=x).actions, low, high)[0])
