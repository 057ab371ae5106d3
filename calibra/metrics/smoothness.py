"""Smoothness of motion: LDLJ and SPARC (Balasubramanian et al.), jerk spikes, velocity jumps."""

import numpy as np

from calibra.metrics.kinematics import as_2d, derivative, moving_mask, sample_times, speed, velocity

JERK_SIGMA = 5.0
MAD_TO_SIGMA = 1.4826  # MAD of a normal distribution times this is its standard deviation
SPARC_PADDING = 4
SPARC_CUTOFF_HZ = 10.0
SPARC_AMPLITUDE_THRESHOLD = 0.05


def compute_ldlj(velocity_profile, fs: float | None = None, timestamps=None) -> float:
    """Log dimensionless jerk, velocity form: -ln((T^3 / v_peak^2) * integral |d2v/dt2|^2 dt).

    Balasubramanian, Melendez-Calderon, Roby-Brami, Burdet (2015), "On the analysis of movement
    smoothness", J NeuroEng Rehabil 12:112. Negative; nearer zero is smoother.

    Args:
        velocity_profile: (T,) speed or (T, D) velocity.
        fs: sampling rate in Hz, when ``timestamps`` is not given.
        timestamps: (T,) sample times in seconds.
    """
    v = as_2d(velocity_profile)
    if v.shape[0] < 4 or not np.all(np.isfinite(v)):
        return float("nan")
    t = sample_times(timestamps, fs, v.shape[0])
    dt = np.diff(t)
    if np.any(dt <= 0):
        return float("nan")
    duration = (t[-1] - t[0]) + np.median(dt)  # N samples span N periods
    peak = speed(v).max()
    if peak <= 0:
        return float("nan")
    a, ta = derivative(v, t)
    j, tj = derivative(a, ta)
    step = np.diff(ta)  # the interval each second difference spans
    integral = np.sum(np.sum(j**2, axis=1) * step)
    if integral <= 0:
        return float("nan")
    return float(-np.log(duration**3 / peak**2 * integral))


def compute_sparc(velocity_profile, fs: float | None = None, timestamps=None, padding: int = SPARC_PADDING,
                  cutoff_hz: float = SPARC_CUTOFF_HZ, threshold: float = SPARC_AMPLITUDE_THRESHOLD) -> float:
    """Spectral arc length of the speed profile (Balasubramanian et al. 2012, 2015).

    The arc length of the normalised magnitude spectrum, zero-padded to 2^(ceil(log2 N) + padding)
    points, from 0 Hz up to the cut-off (or the Nyquist frequency when lower), trimmed to the band
    where the amplitude stays above ``threshold``. Negative; nearer zero is smoother. Irregular
    timestamps are summarised by their median rate.
    """
    s = speed(velocity_profile) if np.ndim(velocity_profile) == 2 else np.abs(np.asarray(velocity_profile, float))
    if s.size < 4 or not np.all(np.isfinite(s)) or s.max() <= 0:
        return float("nan")
    if fs is None:
        fs = 1.0 / np.median(np.diff(np.asarray(timestamps, dtype=np.float64)))
    n_fft = int(2 ** (np.ceil(np.log2(s.size)) + padding))
    freq = np.fft.rfftfreq(n_fft, d=1.0 / fs)
    magnitude = np.abs(np.fft.rfft(s, n_fft))
    magnitude = magnitude / magnitude.max()
    band = freq <= min(cutoff_hz, fs / 2)
    freq, magnitude = freq[band], magnitude[band]
    above = np.flatnonzero(magnitude >= threshold)
    freq, magnitude = freq[above[0]: above[-1] + 1], magnitude[above[0]: above[-1] + 1]
    if freq.size < 2:
        return 0.0
    df = np.diff(freq) / (freq[-1] - freq[0])
    return float(-np.sum(np.hypot(df, np.diff(magnitude))))


def jerk_magnitude(x, timestamps) -> np.ndarray:
    """|d3x/dt3| per frame, by three successive differences over the measured intervals."""
    v, tv = velocity(x, timestamps)
    a, ta = derivative(v, tv)
    j, _ = derivative(a, ta)
    return np.linalg.norm(j, axis=1)


def compute_jerk_spike_rate(x, timestamps, sigma: float = JERK_SIGMA) -> float:
    """Fraction of frames whose jerk magnitude exceeds median + sigma * 1.4826 * MAD of the episode's."""
    j = jerk_magnitude(x, timestamps)
    j = j[np.isfinite(j)]
    if j.size < 3:
        return float("nan")
    median = np.median(j)
    mad = np.median(np.abs(j - median))
    return float(np.mean(j > median + sigma * MAD_TO_SIGMA * mad))


def compute_velocity_discontinuity_rate(x, timestamps) -> float:
    """Fraction of moving frames where the velocity jumps by more than half the sum of the speeds
    on either side: |v_i - v_(i-1)| > (|v_i| + |v_(i-1)|) / 2. Frames slower than 5% of the
    episode's 95th-percentile speed do not count as moving."""
    v, _ = velocity(x, timestamps)
    s = speed(v)
    if s.size < 3:
        return float("nan")
    jump = np.linalg.norm(np.diff(v, axis=0), axis=1)
    limit = (s[1:] + s[:-1]) / 2
    moving = moving_mask(s)[1:]
    if not moving.any():
        return 0.0
    return float(np.mean(jump[moving] > limit[moving]))


def compute_action_state_divergence(action, state) -> float:
    """How far the measured state strays from the command, relative to how far the state moves:
    mean |a_t - s_t| / mean |s_t - mean(s)|. NaN when action and state differ in width (their
    dimensions then do not correspond, e.g. a leader arm's command for a follower arm)."""
    a, s = as_2d(action), as_2d(state)
    if a.shape != s.shape or a.shape[0] < 2:
        return float("nan")
    spread = np.linalg.norm(s - s.mean(axis=0), axis=1).mean()
    if not spread > 0:
        return float("nan")
    return float(np.linalg.norm(a - s, axis=1).mean() / spread)
