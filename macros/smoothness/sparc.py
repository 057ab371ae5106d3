"""sparc: Spectral arc length of the action speed profile (Balasubramanian et al. 2012)."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames
from calibra.metrics.kinematics import speed
from calibra.metrics.segments import Batch

PADDING = 4
CUTOFF_HZ = 10.0
AMPLITUDE_THRESHOLD = 0.05


@metric(
    name="sparc",
    version=1,
    analyzer="smoothness",
    unit="dimensionless arc length",
    better="higher",
    needs=("timestamp", "action"),
    negligible=0.1,
    description=("Spectral arc length of the action speed profile (padding 4, cut-off 10 Hz or Nyquist, amplitude "
                 "threshold 0.05). Negative; nearer zero is smoother."),
    citation=("Balasubramanian, Melendez-Calderon & Burdet 2012, IEEE TBME 59(8); check value -1.41403 "
              "(siva82kb/smoothness)"),
)
def sparc(f: Frames) -> np.ndarray:
    return sparc_batch(f.action_velocity)


def sparc_batch(b: Batch, padding: int = PADDING, cutoff_hz: float = CUTOFF_HZ,
                threshold: float = AMPLITUDE_THRESHOLD) -> np.ndarray:
    """SPARC of each episode's velocity ``b.x``, one FFT call per group of episodes that share a
    padded length: the arc length of the normalised magnitude spectrum, zero-padded to
    2^(ceil(log2 N) + padding) points, from 0 Hz up to the cut-off (or the Nyquist frequency when
    lower), trimmed to the band where the amplitude stays above ``threshold``. The rate is the
    median of the measured intervals."""
    n, seg = b.n, b.seg
    s = speed(b.x)
    c = sg.counts(seg, n)
    starts = np.r_[0, np.cumsum(c)[:-1]]
    out = np.full(n, np.nan)
    dt, dts = sg.diff(b.t, seg)
    with np.errstate(divide="ignore"):
        fs = 1.0 / sg.median(dt, dts, n)
    finite = sg.reduce(np.minimum, np.isfinite(s).astype(float), seg, n, 1.0) > 0
    peak = sg.reduce(np.fmax, s, seg, n)
    ok = (c >= 4) & finite & (peak > 0) & np.isfinite(fs) & (fs > 0)
    n_fft = np.where(c > 0, 2 ** (np.ceil(np.log2(np.maximum(c, 1))) + padding), 0).astype(np.int64)
    for size in np.unique(n_fft[ok]):
        ids = np.flatnonzero(ok & (n_fft == size))
        block = np.zeros((ids.size, int(c[ids].max())))
        e = np.repeat(np.arange(ids.size), c[ids])
        r = np.arange(e.size) - np.repeat(np.r_[0, np.cumsum(c[ids])[:-1]], c[ids])
        block[e, r] = s[np.repeat(starts[ids], c[ids]) + r]
        magnitude = np.abs(np.fft.rfft(block, int(size), axis=1))
        magnitude /= magnitude.max(axis=1, keepdims=True)
        # Each episode's frequency axis is its rate's (np.fft.rfftfreq's k / (size d)). Episodes whose
        # band, 0 Hz to the cut-off, holds as many bins are taken together: their rates differ in
        # the last digits (the median of float32 timestamps), their band's length rarely.
        spacing = 1.0 / (size * (1.0 / fs[ids]))
        k = np.arange(int(size) // 2 + 1)
        in_band = (k[None, :] * spacing[:, None] <= np.minimum(cutoff_hz, fs[ids] / 2)[:, None]).sum(axis=1)
        for bins in np.unique(in_band):
            rows = np.flatnonzero(in_band == bins)
            f, m = k[None, :bins] * spacing[rows][:, None], magnitude[rows, :bins]
            above = m >= threshold
            first = np.argmax(above, axis=1)
            last = m.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1)
            span = np.take_along_axis(f, last[:, None], 1)[:, 0] - np.take_along_axis(f, first[:, None], 1)[:, 0]
            idx = np.arange(m.shape[1] - 1)
            inside = (idx[None, :] >= first[:, None]) & (idx[None, :] < last[:, None])
            with np.errstate(invalid="ignore", divide="ignore"):
                df = np.diff(f, axis=1) / span[:, None]
                arc = np.where(inside, np.hypot(df, np.diff(m, axis=1)), 0.0).sum(axis=1)
            out[ids[rows]] = np.where(span > 0, -arc, 0.0)
    return out


def compute_sparc(velocity_profile, fs: float | None = None, timestamps=None, padding: int = PADDING,
                  cutoff_hz: float = CUTOFF_HZ, threshold: float = AMPLITUDE_THRESHOLD) -> float:
    """Spectral arc length of the speed profile (Balasubramanian et al. 2012, 2015): the episode
    case of the ``sparc`` metric. Negative; nearer zero is smoother.

    Args:
        velocity_profile: (T,) speed or (T, D) velocity.
        fs: sampling rate in Hz, when ``timestamps`` is not given.
        timestamps: (T,) sample times in seconds (their median interval gives the rate).
    """
    v = np.asarray(velocity_profile, dtype=np.float64)
    if timestamps is None:
        if fs is None:
            raise ValueError("give the timestamps or the sampling rate fs")
        timestamps = np.arange(v.shape[0]) / float(fs)
    return float(sparc_batch(Batch.one(v, timestamps), padding, cutoff_hz, threshold)[0])
