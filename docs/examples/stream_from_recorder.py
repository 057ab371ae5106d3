"""Send a recording to `calibra watch --stream` as it happens: one JSON line per frame on its stdin.

In a LeRobot recording loop (lerobot-record, or your own `while` over `robot.get_observation()` and
`robot.send_action(...)`), call ``stream.frame(episode, t, action, state)`` once per control step
and ``stream.end(episode)`` when the episode is saved; calibra records the frames into a folder and
prints a PASS / WARN / FAIL line per episode within seconds. Without a robot at hand, this script
replays a LeRobot dataset through the same calls, as fast as it can:

    python docs/examples/stream_from_recorder.py ../shared/data/lerobot_v30_so101_record_test /tmp/streamed
"""

import json
import subprocess
import sys
from pathlib import Path


class CalibraStream:
    """`calibra watch OUT --stream` as a child process, fed one frame at a time."""

    def __init__(self, out: Path, fps: float, *watch_flags: str):
        self.process = subprocess.Popen([sys.executable, "-m", "calibra", "watch", str(out), "--stream",
                                         "--stream-fps", str(fps), *watch_flags], stdin=subprocess.PIPE, text=True)

    def frame(self, episode: int, t: float, action, state) -> None:
        line = {"episode": episode, "t": float(t), "action": [float(x) for x in action],
                "state": [float(x) for x in state]}
        self.process.stdin.write(json.dumps(line) + "\n")

    def end(self, episode: int) -> None:
        self.process.stdin.write(json.dumps({"episode": episode, "end": True}) + "\n")
        self.process.stdin.flush()

    def close(self) -> int:
        """End the input; calibra judges what is left, prints its summary and exits (0 / 1 / 2)."""
        self.process.stdin.close()
        return self.process.wait()


def replay(dataset: str, out: Path) -> int:
    """Every episode of ``dataset`` sent frame by frame, as a recorder would."""
    import calibra

    with calibra.open(dataset) as ds:
        fps = ds.info["fps"]
        frames = ds.sql("SELECT episode_index, timestamp, action, state FROM steps "
                        "ORDER BY episode_index, frame_index")
    stream = CalibraStream(out, fps, "--remediate")
    current = None
    for episode, t, action, state in frames.iter_rows():
        if current is not None and episode != current:
            stream.end(current)
        current = episode
        stream.frame(episode, t, action, state if state is not None else action)
    if current is not None:
        stream.end(current)
    return stream.close()


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0 if len(sys.argv) == 2 else 3)
    sys.exit(replay(sys.argv[1], Path(sys.argv[2])))
