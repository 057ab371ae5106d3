"""Simulated episodes written as ROS 2 MCAP bags: sensor_msgs/JointState state, a
Float64MultiArray command topic, optionally a camera topic, with mcap-ros2-support's writer."""

from __future__ import annotations

from pathlib import Path

from calibra.lazy import np
from calibra.synth.arm import Episode

_HEADER = """================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
JOINT_STATE = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
FLOAT64_MULTI_ARRAY = """std_msgs/MultiArrayLayout layout
float64[] data
================================================================================
MSG: std_msgs/MultiArrayLayout
MultiArrayDimension[] dim
uint32 data_offset
================================================================================
MSG: std_msgs/MultiArrayDimension
string label
uint32 size
uint32 stride
"""
IMAGE = ("std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\n"
         "uint8[] data\n")
START_NS = 1_700_000_000_000_000_000


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def write_bag(episodes: list[Episode], path: Path, gap_s: float = 5.0, image_shape: tuple[int, int] | None = None,
              state_topic: str = "/joint_states", action_topic: str = "/joint_command", marker_topic: str | None = None,
              chunk_size: int = 1 << 20, seed: int = 0, joint_order: list[int] | None = None,
              velocity: bool = False) -> Path:
    """Write ``episodes`` into one bag, each starting ``gap_s`` after the previous one ended.

    Log times are the episodes' timestamps in nanoseconds; the command of each frame is logged at
    the frame's time, just before its joint state. ``image_shape`` (H, W) adds a mono8 camera topic
    whose payload is random bytes; ``marker_topic`` gets a std_msgs/String at each episode's start.
    ``joint_order`` lists the joints in the order the messages name them (a recorder that orders
    them its own way); ``velocity`` adds JointState.velocity, ten times the position.
    """
    from mcap_ros2.writer import Writer

    rng = np.random.default_rng(seed)
    names = [f"joint_{i}" for i in range(episodes[0].state.shape[1] - 1)] + ["gripper"]
    order = joint_order if joint_order is not None else list(range(len(names)))
    names = [names[i] for i in order]
    with open(path, "wb") as fh:
        writer = Writer(fh, chunk_size=chunk_size)
        joint_state = writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE + _HEADER)
        command = writer.register_msgdef("std_msgs/msg/Float64MultiArray", FLOAT64_MULTI_ARRAY)
        image = writer.register_msgdef("sensor_msgs/msg/Image", IMAGE + _HEADER) if image_shape else None
        marker = writer.register_msgdef("std_msgs/msg/String", "string data\n") if marker_topic else None
        start = START_NS
        for ep in episodes:
            times = start + np.round(np.asarray(ep.timestamp, dtype=np.float64) * 1e9).astype(np.int64)
            if marker is not None:
                writer.write_message(marker_topic, marker, {"data": f"episode {ep.index}"}, log_time=int(times[0]) - 1)
            for t, ns in enumerate(times.tolist()):
                header = {"stamp": _stamp(ns), "frame_id": "base"}
                writer.write_message(action_topic, command, {"layout": {"dim": [], "data_offset": 0},
                                                             "data": ep.action[t].astype(np.float64).tolist()},
                                     log_time=ns)
                position = ep.state[t].astype(np.float64)[order]
                writer.write_message(state_topic, joint_state, {
                    "header": header, "name": names, "position": position.tolist(),
                    "velocity": (10 * position).tolist() if velocity else [], "effort": []}, log_time=ns)
                if image is not None:
                    h, w = image_shape
                    writer.write_message("/camera/image_raw", image, {
                        "header": header, "height": h, "width": w, "encoding": "mono8", "is_bigendian": 0,
                        "step": w, "data": rng.bytes(h * w)}, log_time=ns)
            start = int(times[-1]) + int(gap_s * 1e9)
        writer.finish()
    return Path(path)
