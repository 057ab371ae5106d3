"""MCAP / ROS 2 bags: a joint-state topic is the state, a command topic the action.

The frame clock is the state topic's log times (timestamps from the episode's first frame), so
real timing defects stay visible; each frame's action is the latest command logged at or before
it (zero-order hold). Episodes are one bag each, or split inside a bag by a gap in the state
stream (``split_gap_s``) or by each message on a marker topic (``split_topic``). Messages are read
in log-time order one episode at a time; only the chosen topics are decoded, never an image.
Payloads are CDR (ROS 2, through mcap-ros2-support) or JSON.
"""

import json
import re
from pathlib import Path

import numpy as np

from calibra.adapters import canonical
from calibra.adapters.base import CRITICAL, INFO, WARNING, Feature, Finding, file_key
from calibra.errors import BadInput, CalibraError

NAME = "mcap"
OPTIONS = ("fps", "state_topic", "action_topic", "split_gap_s", "split_topic")
SUFFIX = ".mcap"
JOINT_STATE_SCHEMAS = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
# Numeric-array messages a command topic may carry, besides JointState.
COMMAND_SCHEMAS = JOINT_STATE_SCHEMAS + (
    "std_msgs/msg/Float64MultiArray", "std_msgs/msg/Float32MultiArray", "std_msgs/Float64MultiArray",
    "std_msgs/Float32MultiArray",
)
COMMAND_WORDS = re.compile(r"action|command|cmd|target|goal|desired|leader|teleop", re.IGNORECASE)
VECTOR_FIELDS = ("position", "data", "positions")
MAGIC = b"\x89MCAP0\r\n"
READ_ERRORS = (OSError, ValueError, EOFError, KeyError, AssertionError)  # what a damaged stream raises


def _mcap():
    try:
        from mcap.exceptions import McapError
        from mcap.reader import NonSeekingReader, make_reader
    except ImportError:
        raise CalibraError("reading MCAP needs mcap: pip install 'calibra-robotics[mcap]'") from None

    def reader_for(fh, complete: bool):
        # A bag whose recorder died has no footer: read it front to back, as far as it goes.
        return make_reader(fh) if complete else NonSeekingReader(fh)

    return reader_for, McapError


def _why(exc: Exception) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _complete(path: Path) -> bool:
    """Whether the file ends with MCAP's magic, i.e. its recorder closed it."""
    try:
        with open(path, "rb") as fh:
            fh.seek(-len(MAGIC), 2)
            return fh.read() == MAGIC
    except OSError:
        return False


def _files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    return sorted(p for p in path.rglob(f"*{SUFFIX}") if p.is_file())


def detect(path: Path) -> bool:
    if path.is_file():
        return path.suffix.lower() == SUFFIX
    return path.is_dir() and any(True for _ in _files(path))


def fingerprint(path: Path) -> str:
    return ":".join(file_key(p) for p in _files(path))


class _Topic:
    def __init__(self, name: str, schema: str, encoding: str, count: int | None):
        self.name, self.schema, self.encoding, self.count = name, schema, encoding, count


def _topics(path: Path, reader_for, McapError) -> dict[str, _Topic]:
    """Every channel of a bag: schema name, message encoding and message count.

    The summary section says it all; a bag without one (unfinished, or written without it) is
    scanned, as far as it can be read.
    """
    counts: dict[str, _Topic] = {}
    try:
        with open(path, "rb") as fh:
            reader = reader_for(fh, _complete(path))
            summary = reader.get_summary() if _complete(path) else None
            if summary is not None:
                stats = summary.statistics.channel_message_counts if summary.statistics else {}
                out = {}
                for cid, ch in summary.channels.items():
                    schema = summary.schemas.get(ch.schema_id)
                    out[ch.topic] = _Topic(ch.topic, schema.name if schema else "", ch.message_encoding,
                                           stats.get(cid) if summary.statistics else None)
                return out
            for schema, channel, _ in reader.iter_messages(log_time_order=False):
                t = counts.setdefault(channel.topic, _Topic(channel.topic, schema.name if schema else "",
                                                            channel.message_encoding, 0))
                t.count += 1
    except (McapError, *READ_ERRORS) as exc:
        if not counts:
            problem = ("is truncated: it has no MCAP footer and no complete message before the cut"
                       if not _complete(path) else f"cannot be read as MCAP ({_why(exc)})")
            raise BadInput(path, problem) from None
    if not counts:
        raise BadInput(path, "holds no message (an empty or unfinished MCAP file)")
    return counts


def _choose_topics(path: Path, topics: dict[str, _Topic], state_topic, action_topic) -> tuple[str, str]:
    def live(t: _Topic) -> bool:
        return t.count is None or t.count > 0

    numeric = [f"{t.name} ({t.schema})" for t in topics.values() if live(t) and (
        t.schema in COMMAND_SCHEMAS or t.encoding == "json")]
    listing = (", ".join(numeric) or "no numeric-array topic") + f"; {len(topics)} topics in all"
    for given, role in ((state_topic, "state"), (action_topic, "action")):
        if given and given not in topics:
            raise BadInput(path, f"has no topic '{given}' for --{role}-topic (topics: {listing})")
    joint_states = [t.name for t in topics.values() if t.schema in JOINT_STATE_SCHEMAS and live(t)]
    if state_topic is None:
        if not joint_states:
            raise BadInput(path, f"has no sensor_msgs/JointState topic with messages (topics: {listing})")
        plain = [n for n in joint_states if not COMMAND_WORDS.search(n)] or joint_states
        if len(plain) > 1:
            raise BadInput(path, f"has several JointState topics ({', '.join(plain)}): choose with --state-topic")
        state_topic = plain[0]
    if action_topic is None:
        commands = [t.name for t in topics.values() if live(t) and t.name != state_topic
                    and COMMAND_WORDS.search(t.name) and (t.schema in COMMAND_SCHEMAS or t.encoding == "json")]
        if not commands:
            raise BadInput(path, f"has no command topic for the action; name one with --action-topic "
                                 f"(topics: {listing})")
        if len(commands) > 1:
            raise BadInput(path, f"has several command topics ({', '.join(commands)}): choose with --action-topic")
        action_topic = commands[0]
    return state_topic, action_topic


class _Decoder:
    """Decodes payloads of the chosen channels: JSON directly, CDR through mcap-ros2-support."""

    def __init__(self):
        self._cache = {}

    def __call__(self, schema, channel, data: bytes):
        if channel.message_encoding == "json":
            return json.loads(data)
        key = channel.id
        if key not in self._cache:
            try:
                from mcap_ros2.decoder import DecoderFactory
            except ImportError:
                raise CalibraError("decoding ROS 2 messages needs mcap-ros2-support: "
                                   "pip install 'calibra-robotics[mcap]'") from None
            decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
            if decoder is None:
                raise BadInput(channel.topic, f"message encoding '{channel.message_encoding}' is not supported "
                                              "(CDR and JSON are)")
            self._cache[key] = decoder
        return self._cache[key](data)


def _field(msg, name):
    return msg.get(name) if isinstance(msg, dict) else getattr(msg, name, None)


def _vector(msg) -> tuple[np.ndarray | None, list[str] | None]:
    """The numbers a message carries (JointState.position, MultiArray.data, …) and their joint names."""
    for name in VECTOR_FIELDS:
        values = _field(msg, name)
        if values is not None and len(values) > 0:
            names = _field(msg, "name")
            return np.asarray(values, dtype=np.float64), list(names) if names else None
    return None, None


class _Episode:
    def __init__(self):
        self.state_t: list[int] = []
        self.state: list[np.ndarray] = []
        self.velocity: list[np.ndarray] = []
        self.effort: list[np.ndarray] = []
        self.action_t: list[int] = []
        self.action: list[np.ndarray] = []


def land(root: Path, source: str, steps_dir: Path, action_key: str | None = None, state_key: str | None = None,
         fps: float | None = None, state_topic: str | None = None, action_topic: str | None = None,
         split_gap_s: float | None = None, split_topic: str | None = None, on_step=None):
    """Stream MCAP bags into ``steps_dir``; raise BadInput when they hold no usable joint states."""
    if action_key or state_key:
        raise BadInput(source, "is an MCAP source: choose topics with --state-topic / --action-topic")
    reader_for, McapError = _mcap()
    root = Path(root)
    files = _files(root)
    if not files:
        raise BadInput(root, "holds no .mcap file")
    base = root if root.is_dir() else root.parent
    first_topics = _topics(files[0], reader_for, McapError)
    state_topic, action_topic = _choose_topics(files[0], first_topics, state_topic, action_topic)
    if split_topic and split_topic not in first_topics:
        raise BadInput(files[0], f"has no topic '{split_topic}' for --split-topic")
    findings: list[Finding] = []
    writer = canonical.StepsWriter(steps_dir, float(fps) if fps else 1.0)
    state = _Stream(writer, findings, split_gap_s, declared=bool(fps))
    decode = _Decoder()
    for i, path in enumerate(files):
        if on_step:
            on_step(f"landing {path.name}", done=i, total=len(files))
        rel = str(path.relative_to(base)) if path != base else path.name
        wanted = [state_topic, action_topic] + ([split_topic] if split_topic else [])
        complete = _complete(path)
        if not complete:
            findings.append(Finding("unfinished_bag", CRITICAL,
                                    f"{rel} has no MCAP footer (the recorder did not close it); read front to back "
                                    "as far as it goes", scope="file", file=rel))
        try:
            with open(path, "rb") as fh:
                reader = reader_for(fh, complete)
                for schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=complete):
                    if channel.topic == split_topic:
                        state.flush(rel)
                        continue
                    msg = decode(schema, channel, message.data)
                    if channel.topic == action_topic:  # first: a command logged with a frame is in force at it
                        state.add_action(message.log_time, msg)
                    if channel.topic == state_topic:
                        state.add_state(message.log_time, msg, rel)
        except (McapError, *READ_ERRORS) as exc:
            if len(files) == 1 and not state.frames_seen:
                raise BadInput(path, f"cannot be read as MCAP ({_why(exc)})") from None
            findings.append(Finding("unreadable_file", CRITICAL,
                                    f"{rel} cannot be read to the end ({_why(exc)}); "
                                    "the messages after that point are missing", scope="file", file=rel))
        state.flush(rel, bag_end=True)
    if on_step:
        on_step("landing", done=len(files), total=len(files))
    if not writer.rows:
        raise BadInput(root, f"no frame on {state_topic} has a command on {action_topic} at or before it")
    if not fps:
        writer.fps = state.estimated_fps()
        rates = state.rates()
        if rates and max(rates) > canonical.RATES_AGREE * min(rates):
            shown = ", ".join(f"{r:.3g}" for r in rates[:10]) + (" …" if len(rates) > 10 else "")
            findings.append(Finding("fps_differs", WARNING,
                                    f"the episodes run at different rates ({shown} Hz on {state_topic}): there is no "
                                    "single dataset rate, so each episode is measured against its own; pass --fps "
                                    "to declare one"))
        else:
            findings.append(Finding("fps_estimated", INFO,
                                    f"fps {writer.fps:.3g} Hz is the median rate of {state_topic}; pass --fps to "
                                    "declare the nominal rate"))
    if state.skipped:
        findings.append(Finding("no_command_yet", INFO,
                                f"{state.skipped} frame(s) on {state_topic} came before any command on "
                                f"{action_topic} and were dropped"))
    notes = [f"state: {state_topic} ({first_topics[state_topic].schema})",
             f"action: {action_topic} ({first_topics[action_topic].schema}), latest command at each frame"]
    images = sorted(t.name for t in first_topics.values() if "Image" in t.schema)
    features = [Feature(state_topic, "float64", [state.state_dim or 0], "state", state.names),
                Feature(action_topic, "float64", [state.action_dim or 0], "action", state.action_names)]
    features += [Feature(name, "image", [], "image") for name in images]
    return canonical.build_landing(
        writer, source=source, root=root, format=NAME, format_version="ros2" if any(
            t.encoding == "cdr" for t in first_topics.values()) else "json",
        robot=None, features=features, action_key=action_topic, state_key=state_topic, key_notes=notes,
        image_columns=images, findings=findings, declared={"total_episodes": None},
    )


class _Stream:
    """Accumulates one episode of state and action messages and hands it to the writer."""

    def __init__(self, writer: canonical.StepsWriter, findings: list[Finding], split_gap_s: float | None,
                 declared: bool = False):
        self.writer, self.findings = writer, findings
        self.declared = declared  # --fps given: every episode runs at it
        self.gap_ns = int(split_gap_s * 1e9) if split_gap_s else None
        self.current = _Episode()
        self.index = self.frames_seen = self.skipped = 0
        self.names = self.action_names = None
        self.state_dim = self.action_dim = None
        self.median_dts: list[float] = []

    def add_state(self, t: int, msg, rel: str) -> None:
        vector, names = _vector(msg)
        if vector is None:
            return
        if self.names is None:
            self.names, self.state_dim = names, len(vector)
        elif names and self.names and names != self.names and set(names) == set(self.names):
            order = [names.index(n) for n in self.names]  # joint order changed between messages
            vector = vector[order]
        if self.gap_ns and self.current.state_t and t - self.current.state_t[-1] > self.gap_ns:
            self.flush(rel)
        self.current.state_t.append(t)
        self.current.state.append(vector)
        for field, out in (("velocity", self.current.velocity), ("effort", self.current.effort)):
            values = _field(msg, field)
            out.append(np.asarray(values, dtype=np.float64) if values is not None and len(values) == len(vector)
                       else None)
        self.frames_seen += 1

    def add_action(self, t: int, msg) -> None:
        vector, names = _vector(msg)
        if vector is None:
            return
        if self.action_dim is None:
            self.action_dim, self.action_names = len(vector), names
        self.current.action_t.append(t)
        self.current.action.append(vector)

    def flush(self, rel: str, bag_end: bool = False) -> None:
        ep, self.current = self.current, _Episode()
        if ep.action_t and not bag_end:  # the command in force carries over into the next episode
            self.current.action_t.append(ep.action_t[-1])
            self.current.action.append(ep.action[-1])
        if not ep.state_t:
            return
        # An unfinished bag is read in file order, not log-time order: sort both streams.
        state_order = np.argsort(np.asarray(ep.state_t, dtype=np.int64), kind="stable")
        action_order = np.argsort(np.asarray(ep.action_t, dtype=np.int64), kind="stable")
        ep.state = [ep.state[i] for i in state_order]
        ep.velocity = [ep.velocity[i] for i in state_order]
        ep.effort = [ep.effort[i] for i in state_order]
        ep.action = [ep.action[i] for i in action_order]
        state_t = np.asarray(ep.state_t, dtype=np.int64)[state_order]
        action_t = np.asarray(ep.action_t, dtype=np.int64)[action_order]
        held = np.searchsorted(action_t, state_t, side="right") - 1
        keep = held >= 0
        self.skipped += int((~keep).sum())
        if not keep.any():
            return
        rows = np.flatnonzero(keep)
        try:
            state = np.stack([ep.state[i] for i in rows])
            action = np.stack([ep.action[j] for j in held[keep]])
        except ValueError:
            self.findings.append(Finding("ragged_vector", WARNING, "joint count changes inside the episode; skipped",
                                         scope="episode", episode_index=self.index, file=rel))
            self.index += 1
            return
        t = state_t[keep]
        extras = {}
        for name, values in (("velocity", ep.velocity), ("effort", ep.effort)):
            picked = [values[i] for i in rows]
            if all(v is not None for v in picked):
                extras[name] = np.stack(picked)
        median_dt = float(np.median(np.diff(t))) / 1e9 if len(t) > 1 else 0.0
        if median_dt > 0:
            self.median_dts.append(median_dt)
        self.writer.add(canonical.EpisodeRecord(
            episode_index=self.index, action=action, state=state, timestamp=(t - t[0]) / 1e9, extras=extras,
            source_file=rel, fps=1.0 / median_dt if median_dt > 0 and not self.declared else None,
        ))
        self.index += 1

    def estimated_fps(self) -> float:
        dts = [d for d in self.median_dts if d > 0]
        return 1.0 / float(np.median(dts)) if dts else 1.0

    def rates(self) -> list[float]:
        """Each episode's own rate (1 / its median interval)."""
        return [1.0 / d for d in self.median_dts if d > 0]
