"""--stream: episodes read as JSON lines (from teleoperation software without files) and
recorded as a LeRobot v2.1 dataset an episode at a time, which the watch session then judges like
any recording. A line is a frame, ``{"episode": 3, "t": 0.033, "action": [...], "state": [...]}``,
a finished episode, ``{"episode": 3, "timestamps": [...], "action": [[...]], "state": [[...]]}``,
or the end of one, ``{"episode": 3, "end": true}``; a frame of a new episode, or the end of the
input, also ends the one before. ``task`` may come on any line of an episode.
"""

from __future__ import annotations

import json

from calibra.errors import BadInput
from calibra.lazy import np
from calibra.synth.arm import Episode
from calibra.synth.lerobot_writer import LeRobotV21Writer

DEFAULT_TASK = "streamed episode"


class StreamRecorder:
    def __init__(self, root, fps: float):
        self.root, self.fps = root, fps
        self.writer: LeRobotV21Writer | None = None
        self.current: int | None = None
        self.frames: list[tuple[float, list, list]] = []
        self.task = DEFAULT_TASK
        self.written: list[int] = []
        self.line = 0

    def _problem(self, why: str) -> BadInput:
        return BadInput(f"stdin line {self.line}", why)

    def feed(self, text: str) -> None:
        """One JSON line."""
        self.line += 1
        if not text.strip():
            return
        try:
            row = json.loads(text)
        except json.JSONDecodeError as exc:
            raise self._problem(f"is not JSON ({exc.msg})") from None
        if not isinstance(row, dict) or not isinstance(row.get("episode"), int):
            raise self._problem('needs an integer "episode"')
        episode = row["episode"]
        if self.current is not None and episode != self.current:
            self.finish()
        if episode in self.written:
            raise self._problem(f"episode {episode} was recorded already: each episode's number comes once")
        self.current = episode
        self.task = row.get("task") or self.task
        if "timestamps" in row:
            t, a, s = row["timestamps"], row.get("action"), row.get("state", row.get("action"))
            if not (isinstance(a, list) and len(a) == len(t) == len(s)):
                raise self._problem('a finished episode needs "timestamps", "action" (and "state") of one length')
            self.frames += list(zip(t, a, s, strict=True))
            self.finish()
        elif row.get("end"):
            self.finish()
        else:
            if "t" not in row or "action" not in row:
                raise self._problem('a frame needs "t" and "action" (and "state")')
            self.frames.append((row["t"], row["action"], row.get("state", row["action"])))

    def finish(self) -> None:
        """Write the episode being read, if it has frames."""
        if self.current is None or not self.frames:
            self.current, self.frames = None, []
            return
        try:
            t = np.asarray([f[0] for f in self.frames], dtype=np.float64)
            action = np.asarray([f[1] for f in self.frames], dtype=np.float32).reshape(len(t), -1)
            state = np.asarray([f[2] for f in self.frames], dtype=np.float32).reshape(len(t), -1)
        except (TypeError, ValueError):
            raise self._problem(f"episode {self.current}: every frame needs numbers of one length") from None
        if self.writer is None:
            self.writer = LeRobotV21Writer(self.root, self.fps, action.shape[1], robot_type="streamed",
                                           state_dim=state.shape[1])
        if action.shape[1] != self.writer.dim or state.shape[1] != self.writer.state_dim:
            raise self._problem(f"episode {self.current}: {action.shape[1]} action and {state.shape[1]} state "
                                f"values per frame, the stream started with {self.writer.dim} and "
                                f"{self.writer.state_dim}")
        self.writer.add(Episode(self.current, self.task, t - t[0], action, state))
        self.written.append(self.current)
        self.current, self.frames, self.task = None, [], DEFAULT_TASK

    def close(self) -> None:
        self.finish()
        if self.writer is not None:
            self.writer.close()
