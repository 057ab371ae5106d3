"""nan_count: NaN or infinite values in the episode's action and state vectors.

A Python metric although SQL can say it: over list columns DuckDB needs a lambda per value
(``len(list_filter(action, lambda v: NOT isfinite(v)))``), which cost 780 ms per million frames
of 14-D actions and states in experiments/metric_costs.py, against a few ms for numpy here.
"""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames


@metric(
    name="nan_count",
    version=1,
    analyzer="integrity",
    unit="count of values",
    better="lower",
    needs=("action",),
    description="Number of NaN or infinite values in the episode's action and state vectors.",
    citation="IEEE 754 non-finite values; LeRobot training fails on NaN in normalisation stats",
)
def nan_count(f: Frames) -> np.ndarray:
    # The state counts where the dataset has one; a frame whose state is missing counts as non-finite.
    bad = np.count_nonzero(~np.isfinite(f.action), axis=1)
    if f.state is not None:
        bad = bad + np.count_nonzero(~np.isfinite(f.state), axis=1)
    return sg.total(bad.astype(np.float64), f.seg, f.n)


def compute_nan_count(action, state=None) -> int:
    """Number of NaN or infinite values in one episode's action (and state) arrays."""
    return int(nan_count(Frames.one(action=action, state=state))[0])
