"""stuck_joint_fraction: For the worst joint, the commanded frames in its longest unchanging-state run."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.define import metric
from calibra.metrics.frames import Constants, Frames
from calibra.metrics.kinematics import MOVING_FRACTION

ROUNDING_STEPS = 64  # a range this many float32 steps wide or less is rounding, not motion


@metric(
    name="stuck_joint_fraction",
    version=3,
    relative=True,  # the dataset-wide range: a joint held at its limit is resting, not stuck
    analyzer="integrity",
    unit="fraction of commanded frames",
    better="lower",
    needs=("action", "state"),
    negligible=0.05,
    description=("For the worst joint, the share of its commanded frames (|da| >= 5% of its p95) that fall in its "
                 "longest run of an unchanging state: one long run is a joint that stopped responding. Where action "
                 "and state widths differ and the action is a velocity command: for the worst state dimension, the "
                 "commanded frames in its longest unchanging run that neither starts the episode (a body at rest "
                 "until touched) nor holds the dimension's dataset-wide extreme (a gripper closed against its "
                 "limit); NULL for a position target of another width. A state dimension whose dataset-wide range "
                 "is at most 64 float32 steps (rounding flicker, as a resting object's quaternion shows) never "
                 "counts."),
    citation="actuator fault detection by command/response mismatch (Isermann 2006, Fault-Diagnosis Systems)",
)
def stuck_joint_fraction(f: Frames) -> np.ndarray:
    if f.action.shape[1] != f.state.shape[1]:
        return _unpaired(f)  # other widths: action and state dimensions do not correspond
    n = f.n
    da, sd = f.actions.steps
    ds, _ = f.states.steps
    da = np.abs(da)
    p95 = sg.per_row(sg.quantile(da, sd, n, 0.95), sd)  # (steps, D): each step's episode's p95
    with np.errstate(invalid="ignore"):
        commanded = (da >= MOVING_FRACTION * p95) & (p95 > 0)
    still = ds == 0
    first = sg.first_in_episode(sd)
    flicker = _rounding_only(f.constants.state_low, f.constants.state_high, da.shape[1])
    # Runs of an unchanging state, broken by any change and by every episode start, numbered joint
    # after joint, so that one _longest_run counts every joint's: run r of joint d lies in one
    # episode, labelled d * n + episode (non-decreasing in r).
    width = da.shape[1]
    heads = ~still
    heads |= first[:, None]
    run = np.cumsum(heads.T, axis=1)  # (D, steps): joint by joint, each from 1
    run += np.r_[0, np.cumsum(run[:, -1])[:-1]][:, None] if run.size else 0
    label = np.arange(width)[:, None] * n + sd[None, :]
    longest = _longest_run(run.reshape(-1), (commanded & still).T.reshape(-1).astype(float), label.reshape(-1),
                           n * width).reshape(width, n).T
    total = sg.total(commanded.astype(float), sd, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_joint = np.where(total >= 3, longest / total, 0.0)
    per_joint[:, flicker] = 0.0
    out = per_joint.max(axis=1, initial=0.0)
    out[sg.counts(f.seg, n) < 3] = np.nan
    return out


def _rounding_only(low, high, width: int) -> np.ndarray:
    """(D,) the state dimensions whose dataset-wide range spans at most ROUNDING_STEPS steps of
    float32 at their magnitude: a value that only flickers in its last digits (the w of a resting
    object's quaternion, 1.0 give or take 2^-24) never moved, and a run between two flickers is no
    stuck joint. Recorders store state as float32, so its resolution is the floor of any motion."""
    if low is None or high is None:
        return np.zeros(width, dtype=bool)
    low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
    step = np.spacing(np.maximum(np.abs(low), np.abs(high)).astype(np.float32)).astype(np.float64)
    with np.errstate(invalid="ignore"):
        return (high - low) <= ROUNDING_STEPS * step


def _longest_run(run: np.ndarray, weight: np.ndarray, seg: np.ndarray, n: int) -> np.ndarray:
    """Each episode's largest total ``weight`` over one run; ``run`` numbers the steps' runs from 1,
    non-decreasing, a new run at every episode start."""
    if not run.size:
        return np.zeros(n)
    in_run = np.bincount(run, weights=weight)
    run_seg = np.zeros(run[-1] + 1, dtype=np.int64)
    run_seg[run] = seg
    return sg.reduce(np.maximum, in_run[1:], run_seg[1:], n, 0.0)


def _unpaired(f: Frames) -> np.ndarray:
    """Widths differ, and the action is a velocity command (as most of its dimensions read, see
    :mod:`calibra.metrics.response`): a frame is commanded when any dimension's command is at least
    5% of its 95th percentile, and every state dimension is held against the whole command."""
    n, resp = f.n, f.response
    da, sd = f.actions.steps
    ds, _ = f.states.steps
    command = np.where(sg.per_row(resp.velocity, sd), np.abs(resp.command), np.abs(da))
    p95 = sg.per_row(sg.quantile(command, sd, n, 0.95), sd)
    with np.errstate(invalid="ignore"):
        commanded = ((command >= MOVING_FRACTION * p95) & (p95 > 0)).any(axis=1)
    total = sg.total(commanded.astype(float), sd, n)
    first = sg.first_in_episode(sd)
    frame = np.flatnonzero(f.seg[1:] == f.seg[:-1]) + 1  # the frame each step ends on
    low, high = f.constants.state_low, f.constants.state_high
    flicker = _rounding_only(low, high, ds.shape[1])
    out = np.zeros(n)
    for d in range(ds.shape[1]):
        still = ds[:, d] == 0
        if flicker[d] or not still.any():
            continue
        # A run is a changing step (or an episode's first step) and the unchanging steps after it.
        head = ~still | first
        run = np.cumsum(head)
        excluded = np.zeros(run[-1] + 1, dtype=bool)
        excluded[run[head & first & still]] = True  # unchanged since the episode began: never moved yet
        if low is not None and high is not None:
            held = f.state[frame, d]
            excluded[run[still & ((held <= low[d]) | (held >= high[d]))]] = True
        longest = _longest_run(run, (commanded & still & ~excluded[run]).astype(float), sd, n)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = np.maximum(out, np.where(total >= 3, longest / total, 0.0))
    # A position target: a joint resting while the others move holds its value with its own target
    # unchanged, and which command is its own the widths do not say. Unmeasured.
    out[(sg.counts(f.seg, n) < 3) | ~(resp.velocity_share() > 0.5)] = np.nan
    return out


def compute_stuck_joint_fraction(action, state, state_low=None, state_high=None) -> float:
    """For the worst joint: the share of the frames it is commanded to move (|da| >= 5% of its
    95th percentile) that fall in its longest run of a state that does not change at all. A joint
    that stopped responding is one long run (about 0.7 when it sticks 30% into the episode); a
    coarse encoder that moves now and then is many short runs. Where action and state differ in
    width and the action is a velocity command, every state dimension against the whole command
    (``state_low`` / ``state_high``: the dataset-wide range, whose extremes are limits, not stuck
    values)."""
    constants = Constants(state_low=None if state_low is None else np.asarray(state_low, np.float64),
                          state_high=None if state_high is None else np.asarray(state_high, np.float64))
    return float(stuck_joint_fraction(Frames.one(action=action, state=state, constants=constants))[0])
