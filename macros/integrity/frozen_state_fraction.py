"""frozen_state_fraction: Moving frames whose whole state repeats the previous frame's."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import moving_mask, speed


@metric(
    name="frozen_state_fraction",
    version=1,
    analyzer="integrity",
    unit="fraction of moving frames",
    better="lower",
    needs=("action", "state"),
    negligible=0.02,
    description=("Fraction of frames where the action moves but the whole state vector repeats the previous frame "
                 "exactly."),
    citation="stale-sensor detection (repeated samples while commanded), cf. Kalman-filter innovation checks",
)
def frozen_state_fraction(f: Frames) -> np.ndarray:
    da, sd = f.actions.steps
    ds, _ = f.states.steps
    moving = moving_mask(speed(da), sd, f.n)
    repeats = np.all(ds == 0, axis=1) & moving
    n_moving = sg.total(moving.astype(float), sd, f.n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n_moving > 0, sg.total(repeats.astype(float), sd, f.n) / n_moving, 0.0)
    out[sg.counts(f.seg, f.n) < 3] = np.nan
    return out


def compute_frozen_state_fraction(action, state) -> float:
    """Fraction of moving frames (by the action) whose whole state vector repeats the previous
    frame's exactly: a sensor stream that stopped updating while the robot was commanded."""
    return float(frozen_state_fraction(Frames.one(action=action, state=state))[0])
