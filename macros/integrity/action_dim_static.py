"""action_dim_static: Per action dimension, the share of steps on which the command does not change."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames


@metric(
    name="action_dim_static",
    version=1,
    analyzer="integrity",
    unit="fraction of steps, one per action dimension",
    better="lower",
    needs=("action",),
    table="episode_features",
    description=("Per action dimension, the share of frame-to-frame steps on which the commanded value does not "
                 "change; a dimension near 1 in most episodes is an unused degree of freedom or a stuck actuator."),
    citation=("stuck-at fault detection by run length of unchanged samples (e.g. sensor validation, Yung & Clarke "
              "1989)"),
)
def action_dim_static(f: Frames) -> np.ndarray:
    x, seg, n = f.action, f.seg, f.n
    step = np.zeros(x.shape[0], dtype=bool)
    step[1:] = seg[1:] == seg[:-1]
    same = np.zeros(x.shape, dtype=np.float64)
    same[1:] = (x[1:] == x[:-1]) & step[1:, None]
    steps = sg.reduce(np.add, step.astype(np.float64), seg, n, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sg.reduce(np.add, same, seg, n, 0.0) / steps[:, None]  # NaN for one-frame episodes


def compute_dim_static_fraction(x) -> np.ndarray:
    """The share of steps on which each dimension keeps its value: near 1, an unused degree of
    freedom or a stuck actuator."""
    return action_dim_static(Frames.one(action=x))[0]
