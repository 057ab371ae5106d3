"""The canonical landing for formats that are not Parquet already: episodes streamed into steps/.

A streaming adapter yields one :class:`EpisodeRecord` at a time; :class:`StepsWriter` appends it
to ``steps/part-NNNNN.parquet`` (one row per frame, the canonical columns of DESIGN.md plus the
source's other numeric per-step features) and keeps only the episode table in memory. Frames are
buffered into row groups of a bounded size, so peak memory is about one episode whatever the file
size. Vectors keep the source's precision (float32 or float64): the steps view casts them.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from calibra.adapters.base import WARNING, Feature, Finding, Landing
from calibra.lazy import np, pa, pq

STEPS_FILE = "part-{:05d}.parquet"
ROW_GROUP_FRAMES = 65_536  # frames buffered before a row group is written
ROW_GROUP_BYTES = 32 << 20
FILE_FRAMES = 2_000_000  # frames per steps file before the next one is started
# Where a format stores no control rate: the user's --fps, else this, with a warning.
ASSUMED_FPS = 20.0


# Episode rates within this ratio of each other are one dataset rate (recorder rounding, jitter).
RATES_AGREE = 1.05

@dataclass
class EpisodeRecord:
    """One episode read from a source, in source precision; ``state``/``timestamp`` may be absent."""

    episode_index: int
    action: np.ndarray  # (T, A)
    state: np.ndarray | None = None  # (T, S)
    timestamp: np.ndarray | None = None  # (T,) seconds from the episode's start
    extras: dict[str, np.ndarray] = field(default_factory=dict)  # other numeric per-step features
    task: str | None = None
    source_file: str | None = None
    declared_length: int | None = None
    success: bool | None = None
    split: str | None = None
    fps: float | None = None  # the episode's own rate where the source's episodes run at different rates


def _vectors(values: np.ndarray) -> pa.Array:
    """(T, D) numbers -> list<float> per frame (float64 stays float64; everything else float32)."""
    values = np.asarray(values)
    dtype = np.float64 if values.dtype == np.float64 else np.float32
    flat = np.ascontiguousarray(values.reshape(len(values), -1), dtype=dtype)
    offsets = np.arange(len(flat) + 1, dtype=np.int32) * flat.shape[1]
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(flat.ravel()))


def _column(values: np.ndarray) -> pa.Array:
    values = np.asarray(values)
    if values.ndim == 1:
        return pa.array(values)
    return _vectors(values)


class StepsWriter:
    """Writes episodes into Parquet under ``steps_dir`` and builds the episodes table."""

    def __init__(self, steps_dir: Path, fps: float):
        self.dir = Path(steps_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        # Frames without timestamps are placed at frame / fps; a source that measures its rate
        # from the timestamps may set fps after the last episode.
        self.fps = float(fps)
        self.files: list[Path] = []
        self.findings: list[Finding] = []
        self.rows: list[dict] = []
        self.action_dims: set[int] = set()
        self.state_dims: set[int] = set()
        self._schema: pa.Schema | None = None
        self._writer: pq.ParquetWriter | None = None
        self._buffer: list[pa.Table] = []
        self._buffered_frames = self._buffered_bytes = self._file_frames = 0

    def add(self, ep: EpisodeRecord) -> None:
        n = len(ep.action)
        if n == 0:
            self.findings.append(Finding("empty_episode", WARNING, "episode has no frames; skipped",
                                         scope="episode", episode_index=ep.episode_index, file=ep.source_file))
            return
        if ep.state is not None and len(ep.state) != n:
            self.findings.append(Finding(
                "length_mismatch", WARNING,
                f"action has {n} frames and state {len(ep.state)}; the first {min(n, len(ep.state))} are used",
                scope="episode", episode_index=ep.episode_index, file=ep.source_file))
            n = min(n, len(ep.state))
        timestamp = ep.timestamp[:n] if ep.timestamp is not None else np.arange(n) / self.fps
        columns = {
            "episode_index": pa.array(np.full(n, ep.episode_index, dtype=np.int64)),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "timestamp": pa.array(np.asarray(timestamp, dtype=np.float64)),
            "action": _vectors(ep.action[:n]),
        }
        if ep.state is not None:
            columns["state"] = _vectors(ep.state[:n])
        for name, values in sorted(ep.extras.items()):
            if len(values) >= n:
                columns[name] = _column(values[:n])
        table = pa.table(columns)
        self._append(table, ep)
        self.action_dims.add(int(np.prod(ep.action.shape[1:])))
        if ep.state is not None:
            self.state_dims.add(int(np.prod(ep.state.shape[1:])))
        digest = hashlib.sha1()
        for name in ("timestamp", "action", "state"):
            if name in columns:
                for buf in columns[name].buffers():
                    if buf is not None:
                        digest.update(buf)
        self.rows.append({
            "episode_index": ep.episode_index,
            "n_frames": n,
            "duration_s": float(timestamp[n - 1] - timestamp[0]),
            "task": ep.task,
            "declared_length": ep.declared_length,
            "source_file": ep.source_file,
            "source_key": digest.hexdigest()[:16],  # content, so an unchanged episode is never recomputed
            "success": ep.success,
            "split": ep.split,
            "fps": ep.fps,
        })

    def _append(self, table: pa.Table, ep: EpisodeRecord) -> None:
        if self._schema is None:
            self._schema = table.schema
        elif table.schema != self._schema:
            table = self._conform(table, ep)
        self._buffer.append(table)
        self._buffered_frames += table.num_rows
        self._buffered_bytes += table.nbytes
        if self._buffered_frames >= ROW_GROUP_FRAMES or self._buffered_bytes >= ROW_GROUP_BYTES:
            self._flush()

    def _conform(self, table: pa.Table, ep: EpisodeRecord) -> pa.Table:
        """Give an episode the dataset's schema: missing columns become NULL, new ones are dropped."""
        dropped = sorted(set(table.column_names) - set(self._schema.names))
        if dropped:
            self.findings.append(Finding("schema_drift", WARNING,
                                         f"columns not in the first episode, not landed: {', '.join(dropped)}",
                                         scope="episode", episode_index=ep.episode_index, file=ep.source_file))
        arrays = []
        for fld in self._schema:
            if fld.name in table.column_names:
                arrays.append(table[fld.name].cast(fld.type))
            else:
                arrays.append(pa.nulls(table.num_rows, fld.type))
        return pa.Table.from_arrays(arrays, schema=self._schema)

    def _flush(self) -> None:
        if not self._buffer:
            return
        table = pa.concat_tables(self._buffer)
        self._buffer, self._buffered_frames, self._buffered_bytes = [], 0, 0
        if self._writer is None or self._file_frames >= FILE_FRAMES:
            self._close_file()
            path = self.dir / STEPS_FILE.format(len(self.files))
            self._writer = pq.ParquetWriter(path, self._schema)
            self.files.append(path)
        self._writer.write_table(table, row_group_size=table.num_rows)
        self._file_frames += table.num_rows

    def _close_file(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer, self._file_frames = None, 0

    def close(self) -> None:
        self._flush()
        self._close_file()

    def episodes_table(self) -> pa.Table:
        rows = sorted(self.rows, key=lambda r: r["episode_index"])
        table = pa.table({
            "episode_index": pa.array([r["episode_index"] for r in rows], pa.int64()),
            "n_frames": pa.array([r["n_frames"] for r in rows], pa.int64()),
            "duration_s": pa.array([r["duration_s"] for r in rows], pa.float64()),
            "fps": pa.array([r["fps"] or self.fps for r in rows], pa.float64()),
            "task": pa.array([r["task"] for r in rows], pa.string()),
            "declared_length": pa.array([r["declared_length"] for r in rows], pa.int64()),
            "source_file": pa.array([r["source_file"] for r in rows], pa.string()),
            "source_key": pa.array([r["source_key"] for r in rows], pa.string()),
        })
        for name, dtype in (("success", pa.bool_()), ("split", pa.string())):
            values = [r[name] for r in rows]
            if any(v is not None for v in values):
                table = table.append_column(name, pa.array(values, dtype))
        return table


def vector_feature(name: str, values: np.ndarray, kind: str, names: list[str] | None = None) -> Feature:
    return Feature(name, str(np.asarray(values).dtype), list(np.asarray(values).shape[1:]), kind, names)


def build_landing(writer: StepsWriter, *, source: str, root: Path, format: str, format_version: str,
                  robot: str | None, features: list[Feature], action_key: str, state_key: str | None,
                  key_notes: list[str], image_columns: list[str], findings: list[Finding],
                  declared: dict | None = None) -> Landing:
    """The Landing of a streamed source, once every episode went through ``writer``."""
    writer.close()
    if not writer.rows:
        raise ValueError("no episode with frames")
    if len(writer.action_dims) > 1:
        findings.append(Finding("ragged_vector", WARNING,
                                f"action width differs between episodes: {sorted(writer.action_dims)}"))
    if len(writer.state_dims) > 1:
        findings.append(Finding("ragged_vector", WARNING,
                                f"state width differs between episodes: {sorted(writer.state_dims)}"))
    has_state = "state" in writer._schema.names
    canonical = {"episode_index", "frame_index", "timestamp", "action", "state"}
    columns = {
        "episode_index": '"episode_index"',
        "frame_index": '"frame_index"',
        "timestamp": '"timestamp"',
        "action": '"action"',
        "state": '"state"' if has_state else "NULL",
        "camera_timestamps": "NULL",
    }
    action_dim = max(writer.action_dims)
    state_dim = max(writer.state_dims) if has_state else None
    notes = list(key_notes)
    if has_state and action_dim != state_dim:
        notes.append(f"action has {action_dim} dimensions and state {state_dim}")
    return Landing(
        source=source, root=root, format=format, format_version=format_version, fps=writer.fps, robot=robot,
        features=features, action_key=action_key, state_key=state_key, key_notes=notes,
        data_files=list(writer.files), columns=columns,
        extra_columns=[n for n in writer._schema.names if n not in canonical],
        image_columns=image_columns, union_by_name=False, episodes=writer.episodes_table(),
        findings=findings + writer.findings, declared=declared or {},
        action_dim=action_dim, state_dim=state_dim,
    )
