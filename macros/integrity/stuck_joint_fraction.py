"""stuck_joint_fraction: For the worst joint, the commanded frames in its longest unchanging-state run."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import MOVING_FRACTION


@metric(
    name="stuck_joint_fraction",
    version=1,
    analyzer="integrity",
    unit="fraction of commanded frames",
    better="lower",
    needs=("action", "state"),
    negligible=0.05,
    description=("For the worst joint, the share of its commanded frames (|da| >= 5% of its p95) that fall in its "
                 "longest run of an unchanging state: one long run is a joint that stopped responding. NULL when "
                 "action and state widths differ."),
    citation="actuator fault detection by command/response mismatch (Isermann 2006, Fault-Diagnosis Systems)",
)
def stuck_joint_fraction(f: Frames) -> np.ndarray:
    if f.action.shape[1] != f.state.shape[1]:
        return f.nan()  # other widths: action and state dimensions do not correspond
    n = f.n
    da, sd = f.actions.steps
    ds, _ = f.states.steps
    da = np.abs(da)
    p95 = sg.quantile(da, sd, n, 0.95)  # (n, D)
    with np.errstate(invalid="ignore"):
        commanded = (da >= MOVING_FRACTION * p95[sd]) & (p95[sd] > 0)
    still = ds == 0
    per_joint = np.zeros((n, da.shape[1]))
    first = sg.first_in_episode(sd)
    for d in range(da.shape[1]):  # joints, not episodes: D is small
        # Runs of an unchanging state, broken by any change and by every episode start.
        run = np.cumsum(~still[:, d] | first)
        weight = (commanded[:, d] & still[:, d]).astype(float)
        in_run = np.bincount(run, weights=weight)
        run_seg = np.zeros(run[-1] + 1 if run.size else 0, dtype=np.int64)
        run_seg[run] = sd
        longest = sg.reduce(np.maximum, in_run[1:], run_seg[1:], n, 0.0) if run.size else np.zeros(n)
        total = sg.total(commanded[:, d].astype(float), sd, n)
        with np.errstate(invalid="ignore", divide="ignore"):
            per_joint[:, d] = np.where(total >= 3, longest / total, 0.0)
    out = per_joint.max(axis=1, initial=0.0)
    out[sg.counts(f.seg, n) < 3] = np.nan
    return out


def compute_stuck_joint_fraction(action, state) -> float:
    """For the worst joint: the share of the frames it is commanded to move (|da| >= 5% of its
    95th percentile) that fall in its longest run of a state that does not change at all. A joint
    that stopped responding is one long run (about 0.7 when it sticks 30% into the episode); a
    coarse encoder that moves now and then is many short runs. NaN when action and state differ
    in width: their dimensions then do not correspond."""
    return float(stuck_joint_fraction(Frames.one(action=action, state=state))[0])
