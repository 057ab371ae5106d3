"""action_state_divergence: How far the state strays from the command, relative to how far it moves."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames


@metric(
    name="action_state_divergence",
    version=1,
    analyzer="smoothness",
    unit="ratio (dimensionless)",
    better="lower",
    needs=("action", "state"),
    negligible=0.05,
    description=("Mean |a - s| over mean |s - mean(s)|: how far the state strays from the command relative to how far "
                 "it moves. NULL when widths differ."),
    citation="tracking error normalised by motion amplitude (normalised RMS tracking error, control engineering)",
)
def action_state_divergence(f: Frames) -> np.ndarray:
    a, s, seg, n = f.action, f.state, f.seg, f.n
    if a.shape != s.shape:
        return f.nan()
    centre = sg.mean(s, seg, n)
    spread = sg.mean(sg.row_norm(s - sg.per_row(centre, seg)), seg, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = sg.mean(sg.row_norm(a - s), seg, n) / spread
    out[(sg.counts(seg, n) < 2) | ~(spread > 0)] = np.nan
    return out


def compute_action_state_divergence(action, state) -> float:
    """How far the measured state strays from the command, relative to how far the state moves:
    mean |a_t - s_t| / mean |s_t - mean(s)|. NaN when action and state differ in width (their
    dimensions then do not correspond, e.g. a leader arm's command for a follower arm)."""
    return float(action_state_divergence(Frames.one(action=action, state=state))[0])
