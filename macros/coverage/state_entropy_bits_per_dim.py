"""state_entropy_bits_per_dim: Histogram entropy of the state per dimension over the dataset's range."""

import numpy as np

from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.histogram import dataset_range_entropy, episode_entropy


@metric(
    name="state_entropy_bits_per_dim",
    version=2,
    analyzer="coverage",
    unit="bits",
    better="higher",
    needs=("state",),
    relative=True,
    negligible=0.1,
    description=("Shannon entropy of a 32-bin histogram per state dimension over the dataset's range of that "
                 "dimension, averaged over the dimensions that have a range (0 to 5 bits)."),
    citation="Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)",
)
def state_entropy_bits_per_dim(f: Frames) -> np.ndarray:
    return dataset_range_entropy(f.states, f.constants.state_low, f.constants.state_high)


def compute_state_entropy(x, low=None, high=None) -> float:
    """compute_action_entropy for a state: bits per dimension of a 32-bin histogram over [low,
    high] (the dataset's range; the episode's own when not given)."""
    return episode_entropy(x, low, high)
