"""vel_disc_rate: Moving frames where the action velocity jumps."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import moving_mask, speed
from calibra.metrics.segments import Batch


@metric(
    name="vel_disc_rate",
    version=1,
    analyzer="smoothness",
    unit="fraction of moving frames",
    better="lower",
    needs=("timestamp", "action"),
    negligible=0.01,
    description=("Fraction of moving frames where the action velocity jumps by more than half the sum of the "
                 "neighbouring speeds; frames under 5% of the p95 speed do not count."),
    citation=("velocity discontinuity as in trajectory segmentation (Flash & Hogan 1985 minimum-jerk model: "
              "velocity is continuous)"),
)
def vel_disc_rate(f: Frames) -> np.ndarray:
    return vel_disc_rate_batch(f.action_velocity)


def vel_disc_rate_batch(velocity: Batch) -> np.ndarray:
    """Per episode, from its velocity: the fraction of moving frames whose velocity jumps by more
    than half the sum of the speeds on either side."""
    v, sv = velocity.x, velocity.seg
    s = speed(v)
    moving = moving_mask(s, sv, velocity.n)
    same = sv[1:] == sv[:-1]
    jump = sg.row_norm(v[1:] - v[:-1])[same]
    limit = ((s[1:] + s[:-1]) / 2)[same]
    pair_seg, pair_moving = sv[1:][same], moving[1:][same]
    with np.errstate(invalid="ignore"):
        hit = (jump > limit) & pair_moving
    n_moving = sg.total(pair_moving.astype(float), pair_seg, velocity.n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n_moving > 0, sg.total(hit.astype(float), pair_seg, velocity.n) / n_moving, 0.0)
    out[sg.counts(sv, velocity.n) < 3] = np.nan
    return out


def compute_velocity_discontinuity_rate(x, timestamps) -> float:
    """Fraction of moving frames where the velocity jumps by more than half the sum of the speeds
    on either side: |v_i - v_(i-1)| > (|v_i| + |v_(i-1)|) / 2. Frames slower than 5% of the
    episode's 95th-percentile speed do not count as moving."""
    return float(vel_disc_rate_batch(Frames.one(timestamps, x).action_velocity)[0])
