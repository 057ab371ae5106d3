"""What a Python metric receives: a chunk of whole episodes as flat arrays, and what it may share.

The engine reads the frames from DuckDB once per pass and cuts them into chunks at episode
boundaries; every metric of the pass runs on the same chunk, so the float64 arrays and the
derivatives several metrics take (the action velocity) are built once per chunk, not once per
metric.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from calibra.lazy import np
from calibra.metrics.kinematics import as_2d
from calibra.metrics.response import Response, command_response
from calibra.metrics.segments import Batch

DEFAULT_JERK_SIGMA = 5.0


@dataclass(frozen=True)
class Options:
    """Per-dataset settings metrics read: the declared rate, the jerk-spike sigma, the grippers."""

    fps: float = 0.0
    jerk_sigma: float = DEFAULT_JERK_SIGMA
    gripper_dims: tuple[int, ...] = ()  # 0-based action dimensions


@dataclass(frozen=True)
class Constants:
    """The dataset-wide range of every action and state dimension (for ``relative`` metrics)."""

    action_low: np.ndarray | None = None
    action_high: np.ndarray | None = None
    state_low: np.ndarray | None = None
    state_high: np.ndarray | None = None


@dataclass
class Frames:
    """E episodes stacked end to end: ``t`` (N,), ``action`` (N, Da), ``state`` (N, Ds) or None,
    ``seg`` (N,) the episode number 0..E-1 of each frame (non-decreasing)."""

    t: np.ndarray
    action: np.ndarray | None
    state: np.ndarray | None
    seg: np.ndarray
    n: int
    options: Options = field(default_factory=Options)
    constants: Constants = field(default_factory=Constants)

    @classmethod
    def one(cls, timestamps=None, action=None, state=None, options: Options | None = None,
            constants: Constants | None = None) -> Frames:
        """One episode's arrays (timestamps default to frame numbers)."""
        action, state = (None if x is None else as_2d(x) for x in (action, state))
        length = next(len(x) for x in (timestamps, action, state) if x is not None)
        t = np.arange(length, dtype=np.float64) if timestamps is None else np.asarray(timestamps, np.float64)
        return cls(t, action, state, np.zeros(length, dtype=np.int64), 1,
                   options or Options(), constants or Constants())

    @cached_property
    def actions(self) -> Batch:
        return Batch(self.t, self.action, self.seg, self.n)

    @cached_property
    def states(self) -> Batch:
        return Batch(self.t, self.state, self.seg, self.n)

    @cached_property
    def response(self) -> Response:
        """How the state follows the command, action dimension by state dimension
        (:mod:`calibra.metrics.response`); for action and state of different widths."""
        return command_response(self.actions, self.states, self.options.fps)

    @property
    def action_velocity(self) -> Batch:
        """First differences of the action over the measured intervals, at the interval midpoints."""
        return self.actions.derivative

    def gripper_columns(self) -> list[int]:
        width = self.action.shape[1]
        return [d for d in self.options.gripper_dims if 0 <= d < width]

    def nan(self) -> np.ndarray:
        return np.full(self.n, np.nan)
