"""action_entropy_bits_per_dim: Histogram entropy of the action per dimension over the dataset's range."""

import numpy as np

from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.histogram import dataset_range_entropy, episode_entropy


@metric(
    name="action_entropy_bits_per_dim",
    version=2,
    analyzer="coverage",
    unit="bits",
    better="higher",
    needs=("action",),
    relative=True,
    negligible=0.1,
    description=("Shannon entropy of a 32-bin histogram per action dimension over the dataset's range of that "
                 "dimension, averaged over the dimensions that have a range (0 to 5 bits)."),
    citation="Shannon 1948; state-visitation entropy as a coverage measure (Hazan et al. 2019, ICML)",
)
def action_entropy_bits_per_dim(f: Frames) -> np.ndarray:
    return dataset_range_entropy(f.actions, f.constants.action_low, f.constants.action_high)


def compute_action_entropy(x, low=None, high=None) -> float:
    """Shannon entropy in bits of a 32-bin histogram per dimension over [low, high] (the dataset's
    range of that dimension; the episode's own when not given), averaged over the dimensions with a
    range; 0 where none has one. At most log2(32) = 5 bits."""
    return episode_entropy(x, low, high)
