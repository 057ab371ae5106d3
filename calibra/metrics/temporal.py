"""Timing from the clock (jitter, dropout) and from the motion itself (implied dropout, lag, idling)."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.kinematics import as_2d, moving_mask, speed
from calibra.metrics.segments import Batch

# An interval whose displacement is within this of k times its neighbours' (k >= 2) implies k - 1
# missing frames.
IMPLIED_TOLERANCE = 0.25
# Intervals slower than this fraction of the episode's 95th-percentile displacement are too noisy to
# read a multiple from.
IMPLIED_MIN_FRACTION = 0.2
MAX_LAG_S = 1.0


def compute_jitter_cv(timestamps) -> float:
    """Sample std / mean of the frame intervals (the jitter_cv macro)."""
    dt = np.diff(np.asarray(timestamps, dtype=np.float64))
    if dt.size < 2 or dt.mean() == 0:
        return float("nan")
    return float(dt.std(ddof=1) / dt.mean())


def compute_dropout_rate(timestamps, fps: float) -> float:
    """Estimated missing frames / (frames + missing), missing = sum of max(0, round(dt * fps) - 1)
    (the dropout_rate macro)."""
    ratio = np.diff(np.asarray(timestamps, dtype=np.float64)) * fps
    rounded = np.sign(ratio) * np.floor(np.abs(ratio) + 0.5)  # halves away from zero, as SQL rounds
    missing = np.maximum(rounded - 1, 0).sum()
    return float(missing / (len(timestamps) + missing))


def implied_dropout_rate_batch(b: Batch) -> np.ndarray:
    x, seg, n = b.x, b.seg, b.n
    d, sd = sg.diff(x, seg)
    d = sg.row_norm(d)
    p95 = sg.quantile(d, sd, n, 0.95)
    triple = sd[:-2] == sd[2:]  # the interval and both neighbours lie in one episode
    neighbours, middle, st = ((d[:-2] + d[2:]) / 2)[triple], d[1:-1][triple], sd[1:-1][triple]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(neighbours > 0, middle / neighbours, 0.0)
    k = np.round(ratio)
    hit = (k >= 2) & (np.abs(ratio - k) <= IMPLIED_TOLERANCE) & (middle >= IMPLIED_MIN_FRACTION * p95[st])
    missing = sg.total(np.where(hit, k - 1, 0.0), st, n)
    c = sg.counts(seg, n)
    out = missing / np.maximum(c + missing, 1)
    out[~(p95 > 0)] = 0.0
    finite = sg.reduce(np.minimum, np.all(np.isfinite(x), axis=1).astype(float), seg, n, 1.0) > 0
    out[(c < 4) | ~finite] = np.nan
    return out


def compute_implied_dropout_rate(x) -> float:
    """Dropped frames read from the motion, for datasets whose timestamps are synthetic.

    A frame dropped from a smooth trajectory leaves an interval whose displacement is about twice
    its neighbours' (k times for k - 1 dropped frames). Counts k - 1 for every moving interval
    whose displacement is within 25% of k >= 2 times the mean of its two neighbours', and returns
    missing / (frames + missing).
    """
    return float(implied_dropout_rate_batch(Batch.one(x))[0])


def static_fraction_batch(b: Batch) -> np.ndarray:
    v, _, sv = sg.derivative(b.x, b.t, b.seg)
    s = speed(v)
    keep = np.isfinite(s)
    s, sv = s[keep], sv[keep]
    out = 1.0 - sg.mean(moving_mask(s, sv, b.n).astype(float), sv, b.n)
    out[sg.counts(sv, b.n) < 2] = np.nan
    return out


def compute_static_fraction(x, timestamps) -> float:
    """Fraction of frames slower than 5% of the episode's 95th-percentile speed (idling)."""
    return float(static_fraction_batch(Batch.one(x, timestamps))[0])


def action_obs_lag_batch(actions: Batch, states: np.ndarray, fps: float, max_lag_s: float = MAX_LAG_S):
    """Per episode: the frame lag in [0, fps * max_lag_s] maximising the cross-correlation of the
    z-scored action and state velocities, summed over dimensions (NaN when widths differ)."""
    from scipy.fft import irfft, next_fast_len, rfft  # here: importing scipy.fft costs every command 0.2 s

    seg, n = actions.seg, actions.n
    if actions.x.shape[1] != states.shape[1]:
        return np.full(n, np.nan)  # other widths: action and state dimensions do not correspond
    width = actions.x.shape[1]
    va, sv = sg.diff(actions.x, seg)
    vs, _ = sg.diff(states, seg)
    mean_a, mean_s = sg.mean(va, sv, n), sg.mean(vs, sv, n)
    std_a = np.sqrt(sg.mean((va - mean_a[sv]) ** 2, sv, n))
    std_s = np.sqrt(sg.mean((vs - mean_s[sv]) ** 2, sv, n))
    usable = (std_a > 0) & (std_s > 0)  # (n, width): a dimension that never moves tells nothing
    with np.errstate(invalid="ignore", divide="ignore"):
        za = np.where(usable[sv], (va - mean_a[sv]) / std_a[sv], 0.0)
        zs = np.where(usable[sv], (vs - mean_s[sv]) / std_s[sv], 0.0)
    rows = sg.counts(sv, n)
    max_lag = np.minimum(int(round(fps * max_lag_s)), rows // 2)
    best_lag = np.full(n, np.nan)
    starts = np.r_[0, np.cumsum(rows)[:-1]]
    # Cross-correlation at every lag at once, by FFT over episodes padded to a common length, a
    # chunk of episodes at a time so the spectra stay small.
    chunk = max(1, int(2e7 // max(1, rows.max(initial=1) * 4 * width)))
    for first in range(0, n, chunk):
        ids = np.arange(first, min(n, first + chunk))
        length = int(rows[ids].max(initial=0))
        if length < 2:
            continue
        # Lags up to K need padding to length + K only (no wrap-around below K), not 2 * length.
        n_fft = next_fast_len(length + int(max_lag[ids].max(initial=0)) + 1, real=True)
        # (episode, dimension, frame): the FFT runs along contiguous memory.
        block_a = np.zeros((ids.size, width, length))
        block_s = np.zeros((ids.size, width, length))
        lo, hi = starts[ids[0]], starts[ids[-1]] + rows[ids[-1]]
        e = sv[lo:hi] - ids[0]
        r = np.arange(lo, hi) - starts[sv[lo:hi]]
        block_a[e, :, r], block_s[e, :, r] = za[lo:hi], zs[lo:hi]
        spectrum = np.conj(rfft(block_a, n_fft, axis=2)) * rfft(block_s, n_fft, axis=2)
        cross = irfft(spectrum.sum(axis=1), n_fft, axis=1)  # cross[e, k] = sum_t a[t] s[t+k]
        k = np.arange(int(max_lag[ids].max(initial=0)) + 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            score = cross[:, k] / (rows[ids][:, None] - k[None, :])
        score[k[None, :] > max_lag[ids][:, None]] = -np.inf
        best_lag[ids] = np.argmax(score, axis=1)
    finite = sg.reduce(np.minimum, (np.all(np.isfinite(actions.x), axis=1)
                                    & np.all(np.isfinite(states), axis=1)).astype(float), seg, n, 1.0) > 0
    best_lag[(sg.counts(seg, n) < 8) | ~finite | ~usable.any(axis=1)] = np.nan
    return best_lag


def compute_action_obs_lag(action, state, fps: float, max_lag_s: float = MAX_LAG_S) -> float:
    """Frames by which the state's velocity trails the action's: the lag in [0, fps * max_lag_s]
    maximising their cross-correlation, summed over the dimensions (z-scored). NaN when action and
    state differ in width."""
    return float(action_obs_lag_batch(Batch.one(action), as_2d(state), fps, max_lag_s)[0])
