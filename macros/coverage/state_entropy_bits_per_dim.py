"""state_entropy_bits_per_dim: Histogram entropy of the state per dimension over the dataset's range."""

import numpy as np

from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.histogram import entropy_batch


@metric(
    name="state_entropy_bits_per_dim",
    version=1,
    analyzer="coverage",
    unit="bits",
    better="higher",
    needs=("state",),
    relative=True,
    negligible=0.1,
    description=("Shannon entropy of a 32-bin histogram per state dimension over the dataset's range of that "
                 "dimension, averaged over dimensions (0 to 5 bits)."),
    citation="Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)",
)
def state_entropy_bits_per_dim(f: Frames) -> np.ndarray:
    low, high = f.constants.state_low, f.constants.state_high
    if low is None or len(low) != f.state.shape[1]:
        return f.nan()
    return entropy_batch(f.states, low, high)


def compute_state_entropy(x, low=None, high=None) -> float:
    """compute_action_entropy for a state: bits per dimension of a 32-bin histogram over [low,
    high] (the dataset's range; the episode's own when not given)."""
    x = np.asarray(x, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    if x.shape[0] == 0:
        return float("nan")
    low = np.nanmin(x, axis=0) if low is None else low
    high = np.nanmax(x, axis=0) if high is None else high
    return float(entropy_batch(Frames.one(state=x).states, low, high)[0])
