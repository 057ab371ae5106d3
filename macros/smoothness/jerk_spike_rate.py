"""jerk_spike_rate: Frames whose action jerk is a robust outlier of the episode's jerk."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.segments import MAD_TO_SIGMA, Batch

JERK_SIGMA = 5.0


@metric(
    name="jerk_spike_rate",
    version=2,
    analyzer="smoothness",
    unit="fraction of frames",
    better="lower",
    needs=("timestamp", "action"),
    negligible=0.005,
    description=("Fraction of frames whose action jerk magnitude exceeds median + sigma * 1.4826 * MAD of the "
                 "episode's jerk magnitudes (sigma = 5, --sigma-limit); where the MAD is 0 (an episode standing "
                 "still on most frames) the mean absolute deviation, in MAD units, stands in."),
    citation="robust outlier rule, median +/- k*1.4826*MAD (Leys et al. 2013, J Exp Soc Psychol 49:764)",
)
def jerk_spike_rate(f: Frames) -> np.ndarray:
    return jerk_spike_rate_batch(f.action_velocity, f.options.jerk_sigma)


def jerk_spike_rate_batch(velocity: Batch, sigma: float = JERK_SIGMA) -> np.ndarray:
    """Per episode, from its velocity: the fraction of frames whose jerk magnitude exceeds
    median + sigma * 1.4826 * MAD."""
    jerk = velocity.derivative.derivative
    jm, sj = sg.row_norm(jerk.x), jerk.seg
    keep = np.isfinite(jm)
    jm, sj = jm[keep], sj[keep]
    n = velocity.n
    med = sg.median(jm, sj, n)
    deviation = np.abs(jm - med[sj])
    mad = sg.median(deviation, sj, n)
    # An episode still on more than half its frames has a jerk MAD of 0, and every motion would be a
    # spike: the mean absolute deviation stands in (1.2533 MeanAD = 1.4826 MAD for a normal law).
    mean_ad = sg.mean(deviation, sj, n) * (1.2533 / MAD_TO_SIGMA)
    mad = np.where(mad > 0, mad, mean_ad)
    out = sg.mean((jm > (med + sigma * MAD_TO_SIGMA * mad)[sj]).astype(float), sj, n)
    out[sg.counts(sj, n) < 3] = np.nan
    return out


def compute_jerk_spike_rate(x, timestamps, sigma: float = JERK_SIGMA) -> float:
    """Fraction of frames whose jerk magnitude |d3x/dt3| exceeds median + sigma * 1.4826 * MAD of
    the episode's jerk magnitudes (Leys et al. 2013's robust rule)."""
    return float(jerk_spike_rate_batch(Frames.one(timestamps, x).action_velocity, sigma)[0])
