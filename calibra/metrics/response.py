"""How the state answers the command where action and state dimensions do not correspond one to
one: an end-effector delta command beside a joint or object state (Metaworld, robomimic, Isaac
Lab), a 6-joint command beside a 7-value state.

Per episode, each action dimension is paired with the state dimension whose step follows it most
closely: the peak, over lags 0 to 1 s, of the normalised cross-correlation of the command with
the state's step. The command is either the action itself (a velocity or delta command: the
state moves by it) or the action's step (a position target: the state moves as the target
does), whichever the state follows more closely; the data says which, pair by pair. A lag of 1
is an immediate response in both readings, as in ``action_obs_lag`` with equal widths: the
command recorded at frame t moves the state into frame t + 1.
"""

from __future__ import annotations

from dataclasses import dataclass

from calibra.lazy import np
from calibra.metrics import segments as sg
from calibra.metrics.segments import Batch

MAX_LAG_S = 1.0
STRONG = 0.8  # a pair correlating this closely is a command and its response, not a coincidence
MIN_FRAMES = 8  # fewer frames give a cross-correlation of a handful of products: no pairing
MIN_MOVING = 0.25  # the share of steps a command and a state must change on to be paired
BLOCK_BYTES = 32 << 20  # the cross-correlations of a block of episodes held at once
OFFSET_WINDOW_S = 0.25  # command_offset fits the state's motion over windows this long
HELD_SD = 3.0  # a standstill further out than this, in deviations of the command, is a held command
LOCKED = 0.25  # an interval within this many periods of a whole number sits on the recorder's grid


@dataclass
class Response:
    """Per episode (n,) and per episode and action dimension (n, Da)."""

    lag: np.ndarray  # (n,) frames: the shortest lag of a strong pair; NaN where none
    state_dim: np.ndarray  # (n, Da) the state dimension paired with each action dimension, -1 where none
    pair_lag: np.ndarray  # (n, Da) that pair's own best lag
    r: np.ndarray  # (n, Da) |correlation| at that lag, 0 where none
    velocity: np.ndarray  # (n, Da) True: the state follows the action itself; False: the action's step
    rows: np.ndarray  # (n,) steps in the episode
    starts: np.ndarray  # (n,) each episode's first row in ``command`` and ``state_step``
    command: np.ndarray  # (steps, Da) the action at each step's end frame (a velocity command's value)
    state_step: np.ndarray  # (steps, Ds) s[t + 1] - s[t], per period where the step spans dropped frames

    def velocity_share(self) -> np.ndarray:
        """(n,) the share of each episode's paired action dimensions whose state moves by the
        action's value (a velocity command); NaN where no dimension pairs."""
        paired = self.state_dim >= 0
        count = paired.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return (self.velocity & paired).sum(axis=1) / np.where(count > 0, count, np.nan)


def fast_length(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n: an FFT length pocketfft computes fast."""
    best = 1 << max(0, (n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


def _zscore(x: np.ndarray, seg: np.ndarray, n: int) -> np.ndarray:
    """Each episode's columns centred and scaled to unit variance; a constant column is 0."""
    centred = x - sg.per_row(sg.mean(x, seg, n), seg)
    std = np.sqrt(sg.mean(centred**2, seg, n))
    with np.errstate(invalid="ignore", divide="ignore"):
        # NaN rows: their episode is dropped
        return np.nan_to_num(centred / sg.per_row(np.where(std > 0, std, np.inf), seg))


def elapsed_periods(t: np.ndarray, seg: np.ndarray, n: int, fps: float) -> np.ndarray:
    """(steps,) how many of its episode's shortest steps each step spans, in an episode whose
    every interval sits on a whole number of periods of the nominal rate (within LOCKED), as a
    recorder that drops frames leaves them; 1 everywhere else. A clock whose stamps wander
    (jitter, not drops) gives intervals between whole periods: those are not read as drops, for
    the frames themselves came at the rate."""
    dt, dts = sg.diff(t, seg)
    if not dt.size or not fps > 0:
        return np.ones(dt.size)
    periods = dt * fps
    whole = np.rint(periods)
    on_grid = (whole >= 1) & (np.abs(periods - whole) <= LOCKED)
    locked = sg.reduce(np.minimum, on_grid.astype(np.float64), dts, n, 1.0) > 0
    whole = np.maximum(whole, 1.0)
    unit = sg.reduce(np.minimum, whole, dts, n, 1.0)  # a steady rate below the nominal is no drop
    return np.where(locked[dts], whole / unit[dts], 1.0)


def command_response(actions: Batch, states: Batch, fps: float) -> Response:
    """Each episode's pairing of action to state dimensions, by FFT cross-correlation (each
    episode at an FFT length of its own: a value depends on its episode's frames alone). Takes the
    Frames' batches, whose steps the other metrics of the chunk share. Steps across dropped frames
    count per period (elapsed_periods): over a step of k periods the state moves k times as far
    for one command, which read as a weaker pairing and a command offset."""
    action, state, seg, n = actions.x, states.x, actions.seg, actions.n
    action_step, steps_seg = actions.steps
    state_step, _ = states.steps
    spans = elapsed_periods(actions.t, seg, n, fps)
    if (spans != 1).any():
        action_step, state_step = action_step / spans[:, None], state_step / spans[:, None]
    command = sg.rows(action[1:], seg[1:] == seg[:-1])
    da, ds = action.shape[1], state.shape[1]
    # Rows 0..da-1 of the command block are the action itself, da..2da-1 its step.
    z_command = np.hstack([_zscore(command, steps_seg, n), _zscore(action_step, steps_seg, n)])
    z_state = _zscore(state_step, steps_seg, n)
    rows = sg.counts(steps_seg, n)
    # A sparse signal (a few changing steps: an object touched once, a command held at its limit)
    # correlates perfectly with any pulse of the other at some lag; only a command and a state that
    # change on a good share of the steps can be paired.
    moving = sg.total((state_step != 0).astype(np.int64), steps_seg, n) >= MIN_MOVING * rows[:, None]
    varied = sg.total((action_step != 0).astype(np.int64), steps_seg, n) >= MIN_MOVING * rows[:, None]
    starts = np.r_[0, np.cumsum(rows)[:-1]]
    max_lag = np.minimum(int(round(fps * MAX_LAG_S)) if fps > 0 else 0, rows // 2)
    out = Response(np.full(n, np.nan), np.full((n, da), -1), np.zeros((n, da), dtype=np.int64), np.zeros((n, da)),
                   np.zeros((n, da), dtype=bool), rows, starts, command, state_step)
    if not steps_seg.size:
        return out
    # Episodes are padded to an FFT length of their own (the smallest fast length holding the
    # episode and its lags) and transformed with the others of that length: a value then depends on
    # its episode's frames alone, never on which episodes share its chunk (the rounding would).
    n_ffts = np.array([fast_length(int(r + m + 1)) for r, m in zip(rows, max_lag, strict=True)], dtype=np.int64)
    for n_fft in np.unique(n_ffts[rows >= MIN_FRAMES]):
        group = np.flatnonzero((n_ffts == n_fft) & (rows >= MIN_FRAMES))
        chunk = max(1, BLOCK_BYTES // (2 * da * ds * 2 * int(n_fft) * 8))
        for first in range(0, group.size, chunk):
            _pair(group[first:first + chunk], int(n_fft), out, z_command, z_state, steps_seg, moving, varied, max_lag)
    finite = sg.all_finite(action, seg, n) & sg.all_finite(state, seg, n)
    out.lag[(rows < MIN_FRAMES) | ~finite] = np.nan
    out.r[~finite] = 0.0
    out.state_dim[~finite] = -1
    return out


def _pair(ids, n_fft, out, z_command, z_state, steps_seg, moving, varied, max_lag) -> None:
    """Pair the episodes ``ids`` (one FFT length) into ``out``."""
    rows, starts = out.rows, out.starts
    da, ds = out.r.shape[1], z_state.shape[1]
    k_max = int(max_lag[ids].max(initial=0))
    block_c = np.zeros((ids.size, 2 * da, n_fft))
    block_s = np.zeros((ids.size, ds, n_fft))
    at = np.concatenate([np.arange(starts[i], starts[i] + rows[i]) for i in ids])
    e = np.repeat(np.arange(ids.size), rows[ids])
    r = at - starts[steps_seg[at]]
    block_c[e, :, r], block_s[e, :, r] = z_command[at], z_state[at]
    block_s *= moving[ids][:, :, None]
    block_c *= np.tile(varied[ids], 2)[:, :, None]
    fc = np.conj(np.fft.rfft(block_c, n_fft, axis=2))
    fs = np.fft.rfft(block_s, n_fft, axis=2)
    cross = np.fft.irfft(fc[:, :, None, :] * fs[:, None, :, :], n_fft, axis=3)[..., : k_max + 1]
    # cross[e, c, s, k] = sum_t c[t] s[t+k] over t < rows - k; Pearson's r of the two windows it
    # multiplies, each centred on its own mean (a window where both hold still is not a match).
    k = np.arange(k_max + 1)
    count = np.maximum(rows[ids][:, None] - k[None, :], 1).astype(np.float64)  # (E, K + 1)
    last = np.maximum(rows[ids][:, None] - k[None, :] - 1, 0)  # the command window's last row
    sum_c = np.take_along_axis(np.cumsum(block_c, axis=2), last[:, None, :], axis=2)
    sq_c = np.take_along_axis(np.cumsum(block_c**2, axis=2), last[:, None, :], axis=2)
    sum_s, sq_s = (x.sum(axis=2)[:, :, None] - np.concatenate(
        [np.zeros((ids.size, ds, 1)), np.cumsum(x, axis=2)[:, :, :k_max]], axis=2)
        for x in (block_s, block_s**2))  # the state window: rows k onwards
    mean_c, mean_s = sum_c / count[:, None, :], sum_s / count[:, None, :]
    var_c = np.maximum(sq_c - count[:, None, :] * mean_c**2, 0.0)
    var_s = np.maximum(sq_s - count[:, None, :] * mean_s**2, 0.0)
    covariance = cross - count[:, None, None, :] * mean_c[:, :, None, :] * mean_s[:, None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        score = np.abs(covariance) / np.sqrt(var_c[:, :, None, :] * var_s[:, None, :, :])
    score[score > 1.0 + 1e-9] = 0.0  # a window with (numerically) no variance
    score[np.broadcast_to((k[None, :] > max_lag[ids][:, None])[:, None, None, :], score.shape)] = 0.0
    score = np.nan_to_num(score, posinf=0.0)
    peak_lag = score.argmax(axis=3)  # (E, 2da, ds)
    peak = np.take_along_axis(score, peak_lag[..., None], axis=3)[..., 0]
    # For each action dimension: the better of its two readings, then the best state dimension.
    both = peak.reshape(ids.size, 2, da, ds)
    reading = both.max(axis=3).argmax(axis=1)  # (E, da): 0 the action itself, 1 its step
    chosen = np.take_along_axis(both, reading[:, None, :, None], axis=1)[:, 0]  # (E, da, ds)
    best_state = chosen.argmax(axis=2)
    best_r = np.take_along_axis(chosen, best_state[..., None], axis=2)[..., 0]
    c_index = reading * da + np.arange(da)[None, :]
    e_index = np.arange(ids.size)[:, None]
    has = best_r > 0
    strong = best_r >= STRONG
    pair_lag = peak_lag[e_index, c_index, best_state]
    out.state_dim[ids] = np.where(has, best_state, -1)
    out.pair_lag[ids] = pair_lag
    out.r[ids] = best_r
    out.velocity[ids] = reading == 0
    # The quickest closely followed response: a later one is a body the robot moves (the object
    # it pushes answers the command too, a contact later).
    out.lag[ids] = np.where(strong.any(axis=1), np.where(strong, pair_lag, np.iinfo(np.int64).max).min(axis=1),
                            np.nan)


def command_offsets(resp: Response, fps: float = 0.0) -> np.ndarray:
    """(n, Da): for each action dimension read as a velocity command whose pair correlates at
    least STRONG, the constant the command carries that the state does not follow, in
    standard deviations of the command over the episode: fit the state's motion over a window
    of OFFSET_WINDOW_S = alpha + beta * the command summed over the same window, at the pair's
    lag, and the offset is -alpha / beta per step (the command at which the state stands still).
    NaN where the pair is weak or a position target.

    A window, not a step: a hand that follows its command through a spring (a mocap weld, a
    servo loop) answers one command over several steps, so step against step the fitted gain is
    too small, and in an episode whose commands do not average 0 (a reach in one direction) the
    shortfall reads as an intercept, a bias the clean data does not have. Summed over a window
    longer than the response the gain is whole."""
    n, da = resp.r.shape
    out = np.full((n, da), np.nan)
    window = max(1, int(round(OFFSET_WINDOW_S * fps))) if fps > 0 else 1
    for j in range(da):
        k = resp.pair_lag[:, j]
        use = np.flatnonzero((resp.r[:, j] >= STRONG) & resp.velocity[:, j] & (resp.state_dim[:, j] >= 0)
                             & (resp.rows - k >= MIN_FRAMES))
        if not use.size:
            continue
        # The command and the state step it answers, k steps on, every used episode's pairs end to
        # end: sums by reduceat, each episode's over its own rows (no padding or running sum whose
        # rounding would change with the episodes beside it).
        length = resp.rows[use] - k[use]
        bounds = np.r_[0, np.cumsum(length)[:-1]]
        seg = np.repeat(np.arange(use.size), length)
        at = resp.starts[use][seg] + np.arange(length.sum()) - bounds[seg]
        x = resp.command[at, j]
        y = resp.state_step[at + k[use][seg], resp.state_dim[use, j][seg]]
        dx = x - (np.add.reduceat(x, bounds) / length)[seg]
        step_sd = np.sqrt(np.add.reduceat(dx**2, bounds) / length)
        # Each episode's windows: at most a third of its pairs long, so there are enough of them.
        width = np.clip(np.minimum(window, length // 3), 1, None)
        windows = length - width + 1
        w_bounds = np.r_[0, np.cumsum(windows)[:-1]]
        w_seg = np.repeat(np.arange(use.size), windows)
        first = bounds[w_seg] + np.arange(windows.sum()) - w_bounds[w_seg]
        wx, wy = np.zeros(first.size), np.zeros(first.size)
        for d in range(int(width.max())):
            inside = d < width[w_seg]
            wx += np.where(inside, x[np.minimum(first + d, x.size - 1)], 0.0)
            wy += np.where(inside, y[np.minimum(first + d, y.size - 1)], 0.0)
        mx = np.add.reduceat(wx, w_bounds) / windows
        my = np.add.reduceat(wy, w_bounds) / windows
        wdx = wx - mx[w_seg]
        var = np.add.reduceat(wdx**2, w_bounds) / windows
        # The standstill command is read where the episode's windows pass through it: a reach that
        # commands one direction throughout never stands still, and extrapolating its line to a
        # standstill it never shows turns a small error in the gain into a large offset.
        low = np.minimum.reduceat(wx, w_bounds)
        high = np.maximum.reduceat(wx, w_bounds)
        with np.errstate(invalid="ignore", divide="ignore"):
            beta = np.add.reduceat(wdx * (wy - my[w_seg]), w_bounds) / windows / var
            alpha = my - beta * mx
            still = -alpha / beta  # the windowed command at which the state stands still
            offset = still / width / step_sd
            # A standstill many deviations out is a command held while the state rests against a
            # limit (a gripper squeezed shut): its level is the grip, not a bias.
            seen = ((var > 0) & (beta != 0) & (step_sd > 0) & (still >= low) & (still <= high)
                    & (np.abs(offset) <= HELD_SD))
            out[use, j] = np.where(seen, offset, np.nan)
    return out
