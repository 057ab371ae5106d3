"""ldlj: Log dimensionless jerk of the action velocity (Balasubramanian et al. 2015)."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import as_2d, speed
from calibra.metrics.segments import Batch


@metric(
    name="ldlj",
    version=1,
    analyzer="smoothness",
    unit="nats (log of a dimensionless ratio)",
    better="higher",
    needs=("timestamp", "action"),
    negligible=0.5,
    description=("Log dimensionless jerk of the action velocity: -ln((T^3 / v_peak^2) * integral |d2v/dt2|^2 dt). "
                 "Negative; nearer zero is smoother."),
    citation=("Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet 2015, J NeuroEng Rehabil 12:112; check value "
              "-5.81636 (siva82kb/smoothness)"),
)
def ldlj(f: Frames) -> np.ndarray:
    return ldlj_batch(f.action_velocity)


def ldlj_batch(b: Batch) -> np.ndarray:
    """LDLJ of each episode's velocity profile ``b.x`` sampled at ``b.t``."""
    n, seg, t, v = b.n, b.seg, b.t, b.x
    c = sg.counts(seg, n)
    dt, dts = sg.diff(t, seg)
    bad = (c < 4) | ~sg.all_finite(v, seg, n)
    bad |= sg.reduce(np.maximum, (dt <= 0).astype(float), dts, n, 0.0) > 0
    duration = sg.reduce(np.maximum, t, seg, n) - sg.reduce(np.minimum, t, seg, n) + sg.median(dt, dts, n)
    peak = sg.reduce(np.maximum, speed(v), seg, n)
    acceleration = b.derivative
    jerk = acceleration.derivative
    step, _ = sg.diff(acceleration.t, acceleration.seg)
    integral = sg.total(np.sum(jerk.x**2, axis=1) * step, jerk.seg, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = -np.log(duration**3 / peak**2 * integral)
    out[bad | ~(peak > 0) | ~(integral > 0)] = np.nan
    return out


def compute_ldlj(velocity_profile, fs: float | None = None, timestamps=None) -> float:
    """Log dimensionless jerk, velocity form: -ln((T^3 / v_peak^2) * integral |d2v/dt2|^2 dt).

    Balasubramanian, Melendez-Calderon, Roby-Brami, Burdet (2015), "On the analysis of movement
    smoothness", J NeuroEng Rehabil 12:112. Negative; nearer zero is smoother. T is the duration
    (N samples span N intervals), v_peak the largest speed.

    Args:
        velocity_profile: (T,) speed or (T, D) velocity.
        fs: sampling rate in Hz, when ``timestamps`` is not given.
        timestamps: (T,) sample times in seconds.
    """
    v = as_2d(velocity_profile)
    if timestamps is None:
        if fs is None:
            raise ValueError("give the timestamps or the sampling rate fs")
        timestamps = np.arange(v.shape[0]) / float(fs)
    return float(ldlj_batch(Batch.one(v, timestamps))[0])
