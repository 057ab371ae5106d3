"""MCAP / ROS 2 bags: a joint-state topic is the state, a command topic the action.

The frame clock is the state topic's log times (timestamps from the episode's first frame), so
real timing defects stay visible; each frame's action is the latest command logged at or before
it (zero-order hold). Episodes are one bag each, or split inside a bag by a gap in the state
stream (``split_gap_s``) or by each message on a marker topic (``split_topic``). Messages are read
in log-time order one episode at a time; only the chosen topics are decoded, never an image.
Payloads are CDR (ROS 2, through mcap-ros2-support) or JSON.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from calibra.adapters import canonical, sharded
from calibra.adapters.base import CRITICAL, INFO, WARNING, Feature, Finding, file_key
from calibra.errors import BadInput, CalibraError
from calibra.lazy import np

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
         split_gap_s: float | None = None, split_topic: str | None = None, on_step=None, mapper=None):
    """Stream MCAP bags into ``steps_dir``; raise BadInput when they hold no usable joint states. A
    ``mapper`` (the Ray engine's) reads shards of bags as tasks; the episodes are written here, in
    order, so the numbering and the files are the same as without it."""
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
    jobs = [(str(path), str(path.relative_to(base)) if path != base else path.name, state_topic, action_topic,
             split_topic, split_gap_s, bool(fps)) for path in files]
    seen = _Seen()
    for job, bag in sharded.outcomes(jobs, read_bags, mapper, on_step, lambda job: Path(job[0]).name):
        seen.write(bag, job[1], writer, findings, only_file=Path(job[0]) if len(files) == 1 else None)
    if on_step:
        on_step("landing", done=len(files), total=len(files))
    if not writer.rows:
        raise BadInput(root, f"no frame on {state_topic} has a command on {action_topic} at or before it")
    if not fps:
        writer.fps = seen.estimated_fps()
        rates = seen.rates()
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
    if seen.skipped:
        findings.append(Finding("no_command_yet", INFO,
                                f"{seen.skipped} frame(s) on {state_topic} came before any command on "
                                f"{action_topic} and were dropped"))
    notes = [f"state: {state_topic} ({first_topics[state_topic].schema})",
             f"action: {action_topic} ({first_topics[action_topic].schema}), latest command at each frame"]
    images = sorted(t.name for t in first_topics.values() if "Image" in t.schema)
    features = [Feature(state_topic, "float64", [seen.state_dim or 0], "state", seen.names),
                Feature(action_topic, "float64", [seen.action_dim or 0], "action", seen.action_names)]
    features += [Feature(name, "image", [], "image") for name in images]
    return canonical.build_landing(
        writer, source=source, root=root, format=NAME, format_version="ros2" if any(
            t.encoding == "cdr" for t in first_topics.values()) else "json",
        robot=None, features=features, action_key=action_topic, state_key=state_topic, key_notes=notes,
        image_columns=images, findings=findings, declared={"total_episodes": None},
    )


@dataclass
class _Bag:
    """What one bag holds: its episodes (or why one was skipped) in order, and what the driver
    needs to join bags: joint names, dimensions, frames skipped, each episode's median interval."""

    complete: bool = True
    # ("episode", record) | ("ragged",) | ("error", why, frames before it) | ("bad", path, problem)
    items: list[tuple] = field(default_factory=list)
    names: list[str] | None = None
    state_dim: int | None = None
    action_names: list[str] | None = None
    action_dim: int | None = None
    skipped: int = 0
    median_dts: list[float] = field(default_factory=list)


def read_bags(jobs: list[tuple]) -> list[_Bag]:
    """A map step (the engine may run it on shards of bags): each bag read into its episodes."""
    reader_for, McapError = _mcap()
    out = []
    for path, rel, state_topic, action_topic, split_topic, split_gap_s, declared in jobs:
        path = Path(path)
        complete = _complete(path)
        stream = _Stream(rel, split_gap_s, declared)
        stream.bag.complete = complete
        wanted = [state_topic, action_topic] + ([split_topic] if split_topic else [])
        decode = _Decoder()
        try:
            with open(path, "rb") as fh:
                reader = reader_for(fh, complete)
                for schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=complete):
                    if channel.topic == split_topic:
                        stream.flush()
                        continue
                    msg = decode(schema, channel, message.data)
                    if channel.topic == action_topic:  # first: a command logged with a frame is in force at it
                        stream.add_action(message.log_time, msg)
                    if channel.topic == state_topic:
                        stream.add_state(message.log_time, msg)
        except (McapError, *READ_ERRORS) as exc:
            stream.bag.items.append(("error", _why(exc), stream.frames_seen))
        except BadInput as exc:  # a message encoding calibra cannot decode
            stream.bag.items.append(("bad", str(exc.path), exc.problem))
        stream.flush(bag_end=True)
        out.append(stream.bag)
    return out


class _Stream:
    """Accumulates one episode of a bag's state and action messages at a time."""

    def __init__(self, rel: str, split_gap_s: float | None, declared: bool = False):
        self.rel, self.bag = rel, _Bag()
        self.declared = declared  # --fps given: every episode runs at it
        self.gap_ns = int(split_gap_s * 1e9) if split_gap_s else None
        self.current = _Episode()
        self.frames_seen = 0

    def add_state(self, t: int, msg) -> None:
        vector, names = _vector(msg)
        if vector is None:
            return
        order = _reorder(self.bag.names, names)
        if self.bag.names is None:
            self.bag.names, self.bag.state_dim = names, len(vector)
        if self.gap_ns and self.current.state_t and t - self.current.state_t[-1] > self.gap_ns:
            self.flush()
        self.current.state_t.append(t)
        self.current.state.append(vector if order is None else vector[order])
        for field_name, out in (("velocity", self.current.velocity), ("effort", self.current.effort)):
            values = _field(msg, field_name)
            values = np.asarray(values, dtype=np.float64) if values is not None and len(values) == len(vector) \
                else None
            out.append(values if values is None or order is None else values[order])
        self.frames_seen += 1

    def add_action(self, t: int, msg) -> None:
        vector, names = _vector(msg)
        if vector is None:
            return
        if self.bag.action_dim is None:
            self.bag.action_dim, self.bag.action_names = len(vector), names
        self.current.action_t.append(t)
        self.current.action.append(vector)

    def flush(self, bag_end: bool = False) -> None:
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
        self.bag.skipped += int((~keep).sum())
        if not keep.any():
            return
        rows = np.flatnonzero(keep)
        try:
            state = np.stack([ep.state[i] for i in rows])
            action = np.stack([ep.action[j] for j in held[keep]])
        except ValueError:
            self.bag.items.append(("ragged",))
            return
        t = state_t[keep]
        extras = {}
        for name, values in (("velocity", ep.velocity), ("effort", ep.effort)):
            picked = [values[i] for i in rows]
            if all(v is not None for v in picked):
                extras[name] = np.stack(picked)
        median_dt = float(np.median(np.diff(t))) / 1e9 if len(t) > 1 else 0.0
        if median_dt > 0:
            self.bag.median_dts.append(median_dt)
        self.bag.items.append(("episode", canonical.EpisodeRecord(
            episode_index=-1, action=action, state=state, timestamp=(t - t[0]) / 1e9, extras=extras,
            source_file=self.rel, fps=1.0 / median_dt if median_dt > 0 and not self.declared else None,
        )))


def _reorder(names: list[str] | None, found: list[str] | None) -> list[int] | None:
    """Where the joints named ``names`` sit in a message naming ``found``, when the order changed."""
    if names and found and found != names and set(found) == set(names):
        return [found.index(n) for n in names]
    return None


class _Seen:
    """The bags read so far, joined in order: episode numbering, the first bag's joint names and
    dimensions (later bags' joints put in that order), frames skipped, episode rates."""

    def __init__(self):
        self.index = self.skipped = 0
        self.names = self.action_names = self.state_dim = self.action_dim = None
        self.median_dts: list[float] = []

    def write(self, bag: _Bag, rel: str, writer: canonical.StepsWriter, findings: list[Finding],
              only_file: Path | None) -> None:
        if not bag.complete:
            findings.append(Finding("unfinished_bag", CRITICAL,
                                    f"{rel} has no MCAP footer (the recorder did not close it); read front to back "
                                    "as far as it goes", scope="file", file=rel))
        order = _reorder(self.names, bag.names)
        if self.names is None:
            self.names, self.state_dim = bag.names, bag.state_dim
        if self.action_dim is None:
            self.action_dim, self.action_names = bag.action_dim, bag.action_names
        self.skipped += bag.skipped
        self.median_dts += bag.median_dts
        for item in bag.items:
            if item[0] == "bad":
                raise BadInput(item[1], item[2])
            if item[0] == "error":
                if only_file is not None and not item[2]:
                    raise BadInput(only_file, f"cannot be read as MCAP ({item[1]})")
                findings.append(Finding("unreadable_file", CRITICAL,
                                        f"{rel} cannot be read to the end ({item[1]}); "
                                        "the messages after that point are missing", scope="file", file=rel))
                continue
            if item[0] == "ragged":
                findings.append(Finding("ragged_vector", WARNING, "joint count changes inside the episode; skipped",
                                        scope="episode", episode_index=self.index, file=rel))
            else:
                record = item[1]
                if order is not None:
                    record.state = record.state[:, order]
                    record.extras = {k: v[:, order] for k, v in record.extras.items()}
                record.episode_index = self.index
                writer.add(record)
            self.index += 1

    def estimated_fps(self) -> float:
        dts = [d for d in self.median_dts if d > 0]
        return 1.0 / float(np.median(dts)) if dts else 1.0

    def rates(self) -> list[float]:
        """Each episode's own rate (1 / its median interval)."""
        return [1.0 / d for d in self.median_dts if d > 0]
