"""cure's remedies on one episode's arrays: smooth (Savitzky-Golay), interpolate (onto a uniform
grid) and trim (static ends). Each takes and returns numpy arrays; calibra.transforms.cure_dataset
applies them to a landed dataset."""

from __future__ import annotations

from scipy.interpolate import Akima1DInterpolator, CubicSpline, PchipInterpolator, interp1d
from scipy.ndimage import median_filter
from scipy.signal import savgol_filter
from scipy.spatial.transform import Rotation, Slerp

from calibra.lazy import np

REMEDIES = ("smooth", "interpolate", "trim")
WINDOW_S = 0.25  # the default smoothing window: a quarter second, longer than a spike, shorter than a reach
ORDER = 3
SPIKE_MADS = 6.0  # a spike is this many robust deviations of the frame-to-frame steps off its neighbours...
SPIKE_FLOOR = 0.05  # ...and at least this fraction of the dimension's range...
SPIKE_COUNTS = 4  # ...and this many of its smallest steps (a quantised sensor's few counts of noise are not spikes)
TRIM_THRESHOLD = 0.05  # static: slower than this fraction of the episode's 90th-percentile speed
MIN_LENGTH = 10
DISCRETE_VALUES = 3  # a gripper dimension with this few values in an episode is a command, held not interpolated


INTERPOLANTS = {
    "linear": lambda t, x: interp1d(t, x, axis=0, assume_sorted=True),
    "pchip": lambda t, x: PchipInterpolator(t, x, axis=0),
    "makima": lambda t, x: Akima1DInterpolator(t, x, axis=0, method="makima"),
    "cubic": lambda t, x: CubicSpline(t, x, axis=0),
}


def window_for(hz: float, order: int = ORDER) -> int:
    """The odd window (frames) closest to WINDOW_S at ``hz``, long enough for the polynomial order."""
    w = int(round(WINDOW_S * hz)) | 1
    return max(w, order + 2 if order % 2 else order + 1)


def robust_scale(v: np.ndarray) -> float:
    """1.4826 MAD (a normal law's sigma); where most values are equal and the MAD is 0, the mean
    absolute deviation in the same units (as jerk_spike_rate does)."""
    deviation = np.abs(v - np.median(v)) if len(v) else np.zeros(1)
    mad = 1.4826 * np.median(deviation)
    return float(mad if mad > 0 else 1.2533 * deviation.mean())


def fitted_window(window: int, n: int) -> int:
    """The window used on an episode of ``n`` frames: its longest odd span where it is shorter."""
    return min(window, (n - 1) // 2 * 2 + 1)


def _wrapping(x: np.ndarray) -> np.ndarray:
    """The dimensions that look like angles wrapping at +-pi: within [-pi, pi], jumping by more than pi."""
    if len(x) < 2:
        return np.zeros(x.shape[1], dtype=bool)
    inside = (np.abs(x) <= np.pi + 1e-6).all(axis=0)
    return inside & (np.abs(np.diff(x, axis=0)) > np.pi).any(axis=0)


def smooth(x: np.ndarray, window: int, order: int = ORDER, skip=(), every_frame: bool = False,
           spike_mads: float = SPIKE_MADS, ranges: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """(T, D) values smoothed per dimension, and how many values changed.

    By default only spikes are replaced: a frame further from the 3-frame running median than
    ``spike_mads`` robust deviations of the dimension's frame-to-frame steps (far more than it
    usually moves in one frame), than SPIKE_FLOOR of its range (``ranges``: each dimension's over
    the whole dataset, so a joint that rests in this episode keeps its sensor noise; default the
    episode's) and than SPIKE_COUNTS of its smallest step (a quantised sensor's resolution), takes
    the value of the Savitzky-Golay fit of the running median (the median first, so the spike
    cannot pull the fit towards itself). Motion that lasts two frames or more, however fast, keeps
    its shape.
    ``every_frame`` replaces every frame by the plain Savitzky-Golay fit. The dimensions in
    ``skip`` (grippers) that are commands (at most DISCRETE_VALUES values) are left alone; angles
    that wrap at +-pi are unwrapped first, wrapped back after.
    """
    x = np.array(x, dtype=np.float64, copy=True)
    window = fitted_window(window, len(x))
    if window <= order or len(x) < 3:
        return x, 0
    wrap = _wrapping(x)
    x[:, wrap] = np.unwrap(x[:, wrap], axis=0)
    changed = 0
    for d in range(x.shape[1]):
        span = np.ptp(x[:, d])
        if span == 0 or (d in skip and len(np.unique(x[:, d])) <= DISCRETE_VALUES):
            continue
        if every_frame:
            fit = savgol_filter(x[:, d], window, order, mode="interp")
            changed += int((fit != x[:, d]).sum())
            x[:, d] = fit
            continue
        # A spike is one frame off its neighbours: a 3-frame median removes it and nothing longer.
        median = median_filter(x[:, d], size=3, mode="nearest")
        steps = np.diff(x[:, d])
        moved = np.abs(steps[steps != 0])
        floor = max(SPIKE_FLOOR * (ranges[d] if ranges is not None else span), SPIKE_COUNTS * moved.min())
        spikes = np.abs(x[:, d] - median) > max(spike_mads * robust_scale(steps), floor)
        if spikes.any():
            fit = savgol_filter(median, window, order, mode="interp")
            x[spikes, d] = fit[spikes]
        changed += int(spikes.sum())
    x[:, wrap] = (x[:, wrap] + np.pi) % (2 * np.pi) - np.pi
    return x, changed


def grid(t: np.ndarray, hz: float) -> np.ndarray:
    """The uniform grid at ``hz`` from the episode's first timestamp to its last."""
    n = int(round((t[-1] - t[0]) * hz)) + 1 if len(t) else 0
    return t[0] + np.arange(n) / hz if n else t.copy()


def interpolate(t: np.ndarray, x: np.ndarray, new_t: np.ndarray, quat_blocks=(), hold=(),
                kind: str = "linear") -> np.ndarray:
    """(T, D) values sampled at ``t`` resampled at ``new_t``: linear per dimension, SLERP for each
    quaternion block (its first dimension; four values, either component order), the previous value
    held for the dimensions in ``hold`` that take at most DISCRETE_VALUES values (a gripper command
    that is open or closed is never half-way; a gripper position that moves is interpolated)."""
    if len(t) < 2 or not x.shape[1]:
        return np.repeat(x[:1], len(new_t), axis=0) if len(x) else x
    at = np.clip(new_t, t[0], t[-1])
    out = INTERPOLANTS[kind](t, x)(at)
    previous = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 1)
    for d in hold:
        if len(np.unique(x[:, d])) <= DISCRETE_VALUES:  # a gripper position that moves is interpolated
            out[:, d] = x[previous, d]
    for q in quat_blocks:
        block = x[:, q:q + 4]
        norms = np.linalg.norm(block, axis=1)
        if (norms > 0).all():
            out[:, q:q + 4] = Slerp(t, Rotation.from_quat(block / norms[:, None]))(at).as_quat()
            # keep each quaternion on the source's side of the sphere (q and -q are one rotation)
            nearest = x[np.clip(np.searchsorted(t, at), 0, len(t) - 1), q:q + 4]
            flip = (out[:, q:q + 4] * nearest).sum(axis=1) < 0
            out[flip, q:q + 4] *= -1
    return out


def static_ends(x: np.ndarray, threshold: float = TRIM_THRESHOLD, min_length: int = MIN_LENGTH) -> tuple[int, int]:
    """(first, stop): the frames to keep, x[first:stop], once the static start and end are cut.

    A frame is moving when the step to the next one, each dimension scaled by its range over the
    episode, is faster than ``threshold`` of the episode's 90th-percentile step. The last resting
    frame before the motion and the first after it are kept; never fewer than ``min_length`` frames.
    """
    n = len(x)
    if n <= min_length or n < 3:
        return 0, n
    span = np.ptp(x, axis=0)
    live = span > 0
    if not live.any():
        return 0, n
    speed = np.linalg.norm(np.diff(x[:, live], axis=0) / span[live], axis=1)
    moving = np.flatnonzero(speed > threshold * np.quantile(speed, 0.9))
    if not moving.size:
        return 0, n
    first, stop = int(moving[0]), int(moving[-1]) + 2
    short = min_length - (stop - first)
    if short > 0:  # give back frames at both ends, as evenly as the episode allows
        first = max(0, first - (short + 1) // 2)
        stop = min(n, first + max(min_length, stop - first))
        first = max(0, stop - min_length) if stop - first < min_length else first
    return first, stop
