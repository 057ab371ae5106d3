"""action_obs_lag: Frames by which the state's velocity trails the action's."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Frames, Options
from calibra.metrics.response import MAX_LAG_S, fast_length


@metric(
    name="action_obs_lag",
    version=2,
    analyzer="temporal",
    unit="frames",
    better="lower",
    needs=("action", "state"),
    negligible=1,
    description=("Frames of lag (0 to 1 s) maximising the cross-correlation of action velocity and state velocity, "
                 "summed over dimensions (1 is an immediate response). Where action and state widths differ, each "
                 "action dimension is paired with the state dimension whose step follows it most closely, the "
                 "action read as a velocity command or a position target as the data says."),
    citation="time-delay estimation by cross-correlation (Knapp & Carter 1976)",
)
def action_obs_lag(f: Frames) -> np.ndarray:
    if f.action.shape[1] != f.state.shape[1]:
        return f.response.lag  # no dimension-by-dimension correspondence: pair them by the data
    return action_obs_lag_batch(f)


def action_obs_lag_batch(f: Frames, max_lag_s: float = MAX_LAG_S) -> np.ndarray:
    """Per episode: the frame lag in [0, fps * max_lag_s] maximising the cross-correlation of the
    z-scored action and state velocities, summed over dimensions (equal widths)."""
    seg, n, fps = f.seg, f.n, f.options.fps
    width = f.action.shape[1]
    va, sv = f.actions.steps
    vs, _ = f.states.steps
    centred_a, centred_s = va - sg.per_row(sg.mean(va, sv, n), sv), vs - sg.per_row(sg.mean(vs, sv, n), sv)
    std_a = np.sqrt(sg.mean(centred_a**2, sv, n))
    std_s = np.sqrt(sg.mean(centred_s**2, sv, n))
    usable = (std_a > 0) & (std_s > 0)  # (n, width): a dimension that never moves tells nothing
    with np.errstate(invalid="ignore", divide="ignore"):
        # x / inf is 0: a dimension that is not usable contributes nothing
        za = centred_a / sg.per_row(np.where(usable, std_a, np.inf), sv)
        zs = centred_s / sg.per_row(np.where(usable, std_s, np.inf), sv)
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
        n_fft = fast_length(length + int(max_lag[ids].max(initial=0)) + 1)
        # Frames placed as whole rows (episode, frame, dimension), then turned to (episode,
        # dimension, frame) so the FFT runs along contiguous memory: a scatter into the turned
        # block directly took twice as long.
        lo, hi = starts[ids[0]], starts[ids[-1]] + rows[ids[-1]]
        at = (sv[lo:hi] - ids[0]) * length + np.arange(lo, hi) - sg.per_row(starts, sv[lo:hi])
        block_a, block_s = (_turned(z[lo:hi], at, ids.size, length) for z in (za, zs))
        spectrum = np.conj(np.fft.rfft(block_a, n_fft, axis=2))
        spectrum *= np.fft.rfft(block_s, n_fft, axis=2)  # in place: no third spectrum-sized array
        cross = np.fft.irfft(spectrum.sum(axis=1), n_fft, axis=1)  # cross[e, k] = sum_t a[t] s[t+k]
        k = np.arange(int(max_lag[ids].max(initial=0)) + 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            score = cross[:, k] / (rows[ids][:, None] - k[None, :])
        score[k[None, :] > max_lag[ids][:, None]] = -np.inf
        best_lag[ids] = np.argmax(score, axis=1)
    finite = sg.all_finite(f.action, seg, n) & sg.all_finite(f.state, seg, n)
    best_lag[(sg.counts(seg, n) < 8) | ~finite | ~usable.any(axis=1)] = np.nan
    return best_lag


def _turned(values: np.ndarray, at: np.ndarray, episodes: int, length: int) -> np.ndarray:
    """(episodes, width, length) zeros with ``values``' rows at the flat frame positions ``at``."""
    block = np.zeros((episodes * length, values.shape[1]))
    block[at] = values
    return np.ascontiguousarray(block.reshape(episodes, length, -1).transpose(0, 2, 1))


def compute_action_obs_lag(action, state, fps: float) -> float:
    """Frames by which the state's velocity trails the action's: the lag in [0, fps * 1 s]
    maximising their cross-correlation, summed over the dimensions (z-scored). Where action and
    state differ in width, over the pairs :mod:`calibra.metrics.response` finds."""
    return float(action_obs_lag(Frames.one(action=action, state=state, options=Options(fps=fps)))[0])
