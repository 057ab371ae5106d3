"""static_fraction: Frames where the operator idles."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import moving_mask, speed


@metric(
    name="static_fraction",
    version=1,
    analyzer="temporal",
    unit="fraction of frames",
    better="lower",
    needs=("timestamp", "action"),
    negligible=0.05,
    description=("Fraction of frames slower than 5% of the episode's 95th-percentile action speed (the operator "
                 "idling)."),
    citation=("idle-segment detection by a speed threshold relative to peak speed (e.g. movement onset at 5% of "
              "peak velocity)"),
)
def static_fraction(f: Frames) -> np.ndarray:
    velocity = f.action_velocity
    s = speed(velocity.x)
    keep = np.isfinite(s)
    s, sv = s[keep], velocity.seg[keep]
    out = 1.0 - sg.mean(moving_mask(s, sv, f.n).astype(float), sv, f.n)
    out[sg.counts(sv, f.n) < 2] = np.nan
    return out


def compute_static_fraction(x, timestamps) -> float:
    """Fraction of frames slower than 5% of the episode's 95th-percentile speed (idling)."""
    return float(static_fraction(Frames.one(timestamps, x))[0])
