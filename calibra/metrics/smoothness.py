"""Smoothness of motion: LDLJ and SPARC (Balasubramanian et al.), jerk spikes, velocity jumps,
and how far the state strays from the command. Each ``*_batch`` function takes a Batch of
episodes and returns one value per episode; ``compute_*`` is the one-episode case."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.kinematics import as_2d, moving_mask, speed
from calibra.metrics.segments import Batch

JERK_SIGMA = 5.0
MAD_TO_SIGMA = 1.4826  # MAD of a normal distribution times this is its standard deviation
SPARC_PADDING = 4
SPARC_CUTOFF_HZ = 10.0
SPARC_AMPLITUDE_THRESHOLD = 0.05


def ldlj_batch(b: Batch) -> np.ndarray:
    """LDLJ of each episode's velocity profile ``b.x`` sampled at ``b.t``."""
    n, seg, t, v = b.n, b.seg, b.t, b.x
    c = sg.counts(seg, n)
    dt, dts = sg.diff(t, seg)
    bad = (c < 4) | (sg.reduce(np.maximum, (~np.all(np.isfinite(v), axis=1)).astype(float), seg, n, 0.0) > 0)
    bad |= sg.reduce(np.maximum, (dt <= 0).astype(float), dts, n, 0.0) > 0
    duration = sg.reduce(np.maximum, t, seg, n) - sg.reduce(np.minimum, t, seg, n) + sg.median(dt, dts, n)
    peak = sg.reduce(np.maximum, speed(v), seg, n)
    a, ta, sa = sg.derivative(v, t, seg)
    j, _, sj = sg.derivative(a, ta, sa)
    step, _ = sg.diff(ta, sa)
    integral = sg.total(np.sum(j**2, axis=1) * step, sj, n)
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


def sparc_batch(b: Batch, padding: int = SPARC_PADDING, cutoff_hz: float = SPARC_CUTOFF_HZ,
                threshold: float = SPARC_AMPLITUDE_THRESHOLD) -> np.ndarray:
    """compute_sparc of each episode's velocity ``b.x``, one FFT call per group of episodes that
    share a padded length."""
    n, seg = b.n, b.seg
    s = speed(b.x)
    c = sg.counts(seg, n)
    starts = np.r_[0, np.cumsum(c)[:-1]]
    out = np.full(n, np.nan)
    dt, dts = sg.diff(b.t, seg)
    fs = 1.0 / sg.median(dt, dts, n)
    finite = sg.reduce(np.minimum, np.isfinite(s).astype(float), seg, n, 1.0) > 0
    peak = sg.reduce(np.fmax, s, seg, n)
    ok = (c >= 4) & finite & (peak > 0) & np.isfinite(fs) & (fs > 0)
    n_fft = np.where(c > 0, 2 ** (np.ceil(np.log2(np.maximum(c, 1))) + padding), 0).astype(np.int64)
    for size in np.unique(n_fft[ok]):
        ids = np.flatnonzero(ok & (n_fft == size))
        block = np.zeros((ids.size, int(c[ids].max())))
        e = np.repeat(np.arange(ids.size), c[ids])
        r = np.concatenate([np.arange(k) for k in c[ids]])
        block[e, r] = s[np.repeat(starts[ids], c[ids]) + r]
        magnitude = np.abs(np.fft.rfft(block, int(size), axis=1))
        magnitude /= magnitude.max(axis=1, keepdims=True)
        for rate in np.unique(fs[ids]):  # episodes at one rate share a frequency axis
            rows = np.flatnonzero(fs[ids] == rate)
            freq = np.fft.rfftfreq(int(size), d=1.0 / rate)
            band = freq <= min(cutoff_hz, rate / 2)
            f, m = freq[band], magnitude[rows][:, band]
            above = m >= threshold
            first = np.argmax(above, axis=1)
            last = m.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1)
            span = f[last] - f[first]
            idx = np.arange(m.shape[1] - 1)
            inside = (idx[None, :] >= first[:, None]) & (idx[None, :] < last[:, None])
            with np.errstate(invalid="ignore", divide="ignore"):
                df = np.diff(f)[None, :] / span[:, None]
                arc = np.where(inside, np.hypot(df, np.diff(m, axis=1)), 0.0).sum(axis=1)
            out[ids[rows]] = np.where(span > 0, -arc, 0.0)
    return out


def jerk_spike_rate_batch(b: Batch, sigma: float = JERK_SIGMA) -> np.ndarray:
    """Per episode: the fraction of frames whose jerk magnitude exceeds median + sigma * 1.4826 * MAD."""
    v, tv, sv = sg.derivative(b.x, b.t, b.seg)
    a, ta, sa = sg.derivative(v, tv, sv)
    j, _, sj = sg.derivative(a, ta, sa)
    jm = sg.row_norm(j)
    keep = np.isfinite(jm)
    jm, sj = jm[keep], sj[keep]
    med = sg.median(jm, sj, b.n)
    mad = sg.median(np.abs(jm - med[sj]), sj, b.n)
    out = sg.mean((jm > (med + sigma * MAD_TO_SIGMA * mad)[sj]).astype(float), sj, b.n)
    out[sg.counts(sj, b.n) < 3] = np.nan
    return out


def compute_jerk_spike_rate(x, timestamps, sigma: float = JERK_SIGMA) -> float:
    """Fraction of frames whose jerk magnitude |d3x/dt3| exceeds median + sigma * 1.4826 * MAD of
    the episode's jerk magnitudes (Leys et al. 2013's robust rule)."""
    return float(jerk_spike_rate_batch(Batch.one(x, timestamps), sigma)[0])


def vel_disc_rate_batch(b: Batch) -> np.ndarray:
    """Per episode: the fraction of moving frames whose velocity jumps by more than half the sum
    of the speeds on either side."""
    v, _, sv = sg.derivative(b.x, b.t, b.seg)
    s = speed(v)
    moving = moving_mask(s, sv, b.n)
    same = sv[1:] == sv[:-1]
    jump = sg.row_norm(v[1:] - v[:-1])[same]
    limit = ((s[1:] + s[:-1]) / 2)[same]
    pair_seg, pair_moving = sv[1:][same], moving[1:][same]
    with np.errstate(invalid="ignore"):
        hit = (jump > limit) & pair_moving
    n_moving = sg.total(pair_moving.astype(float), pair_seg, b.n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n_moving > 0, sg.total(hit.astype(float), pair_seg, b.n) / n_moving, 0.0)
    out[sg.counts(sv, b.n) < 3] = np.nan
    return out


def compute_velocity_discontinuity_rate(x, timestamps) -> float:
    """Fraction of moving frames where the velocity jumps by more than half the sum of the speeds
    on either side: |v_i - v_(i-1)| > (|v_i| + |v_(i-1)|) / 2. Frames slower than 5% of the
    episode's 95th-percentile speed do not count as moving."""
    return float(vel_disc_rate_batch(Batch.one(x, timestamps))[0])


def action_state_divergence_batch(actions: Batch, states: np.ndarray) -> np.ndarray:
    a, s, seg, n = actions.x, states, actions.seg, actions.n
    if a.shape != s.shape:
        return np.full(n, np.nan)
    centre = sg.mean(s, seg, n)
    spread = sg.mean(sg.row_norm(s - centre[seg]), seg, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = sg.mean(sg.row_norm(a - s), seg, n) / spread
    out[(sg.counts(seg, n) < 2) | ~(spread > 0)] = np.nan
    return out


def compute_action_state_divergence(action, state) -> float:
    """How far the measured state strays from the command, relative to how far the state moves:
    mean |a_t - s_t| / mean |s_t - mean(s)|. NaN when action and state differ in width (their
    dimensions then do not correspond, e.g. a leader arm's command for a follower arm)."""
    a, s = as_2d(action), as_2d(state)
    return float(action_state_divergence_batch(Batch.one(a), s)[0]) if a.shape == s.shape else float("nan")


CONTACT_SIGMA = 3.0


def contact_density_batch(actions: Batch, states: np.ndarray, sigma: float = CONTACT_SIGMA) -> np.ndarray:
    a, s, seg, n = actions.x, states, actions.seg, actions.n
    if a.shape != s.shape:
        return np.full(n, np.nan)
    error = sg.row_norm(a - s)
    med = sg.median(error, seg, n)
    mad = sg.median(np.abs(error - med[seg]), seg, n)
    out = sg.mean((error > (med + sigma * MAD_TO_SIGMA * mad)[seg]).astype(float), seg, n)
    out[sg.counts(seg, n) < 3] = np.nan
    return out


def compute_contact_density(action, state, sigma: float = CONTACT_SIGMA) -> float:
    """Fraction of frames where the state trails the command unusually far: the tracking error
    |a - s| exceeds median + 3 * 1.4826 * MAD of the episode's errors, as when the arm pushes
    against an object or grips it. A proxy for contact where no force sensor is recorded; NaN
    when action and state differ in width."""
    a, s = as_2d(action), as_2d(state)
    return float(contact_density_batch(Batch.one(a), s, sigma)[0]) if a.shape == s.shape else float("nan")
