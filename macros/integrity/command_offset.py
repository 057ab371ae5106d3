"""command_offset: A constant in the recorded commands that the state's motion does not follow."""

import warnings

import numpy as np

from calibra.metrics.define import metric
from calibra.metrics.frames import Frames, Options
from calibra.metrics.response import command_offsets


@metric(
    name="command_offset",
    version=2,
    analyzer="integrity",
    unit="standard deviations of the command",
    better="lower",
    needs=("action", "state"),
    negligible=0.1,
    description=("Where action and state widths differ: over the action dimensions read as velocity commands that "
                 "a state dimension follows closely (|r| >= 0.8), the median |command at which that state stands "
                 "still|, in standard deviations of the command, fitted over 0.25 s windows of command and motion "
                 "(a response spread over several frames), read where the episode's windows pass through that "
                 "standstill and it lies within 3 deviations (further out, a command held against a limit). A "
                 "constant bias in the recorded actions, which smoothness metrics do not see. NULL with equal widths "
                 "(the action is then read as a position target, whose offset is tracking error: "
                 "action_state_divergence) and where no pair is strong."),
    citation="actuator bias as the intercept of a command/response regression (Isermann 2006, Fault-Diagnosis "
             "Systems)",
)
def command_offset(f: Frames) -> np.ndarray:
    if f.action.shape[1] == f.state.shape[1]:
        return f.nan()
    offsets = np.abs(command_offsets(f.response, f.options.fps))
    with warnings.catch_warnings():  # an episode without a strong pair is NaN, as it should be
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(offsets, axis=1)


def compute_command_offset(action, state, fps: float) -> float:
    """The median over closely followed velocity-command dimensions of |the command at which the
    state stands still| in standard deviations of the command; NaN with equal widths."""
    return float(command_offset(Frames.one(action=action, state=state, options=Options(fps=fps)))[0])
