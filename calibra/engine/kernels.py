"""Run the Python metrics: DuckDB streams the frames flat, the engine cuts them into chunks of
whole episodes, and every metric of the pass runs on each chunk (calibra.metrics.frames).

No per-episode nested lists are built: the action and state columns arrive as Arrow lists of
one width whose values are already one flat buffer, reshaped (N, D) without a copy. Each chunk
also yields every episode's per-dimension moments (count, min, max, mean, sum of squared
deviations), from which the dataset's ranges are combined without another scan.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa

from calibra import sqlfiles
from calibra.engine.macros import Macro
from calibra.metrics import segments as sg
from calibra.metrics.frames import Constants, Frames, Options

# Frames per chunk: large enough that numpy's per-call overhead vanishes, small enough that a
# metric's float64 temporaries stay a few MB.
CHUNK_FRAMES = 16384
ROLES = ("action", "state")
MOMENTS = ("count", "min", "max", "mean", "m2")
# This file decides what the metrics receive: a change to it makes every materialised value stale.
ENGINE_HASH = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


def moment_column(role: str, moment: str) -> str:
    """The hidden episode_metrics column holding one per-dimension moment of one role."""
    return f"_{role}_{moment}"


MOMENT_COLUMNS = [moment_column(r, m) for r in ROLES for m in MOMENTS]


class Unordered(Exception):
    """The frames did not arrive episode by episode in frame order: ask again, sorted."""


@dataclass
class Chunk:
    """Whole episodes as read: ``ids`` (E,), ``seg`` (N,), ``t`` (N,) float64, and per role the
    float32 values (N, D) with the episodes whose every frame has that width (``ok``, (E,))."""

    ids: np.ndarray
    seg: np.ndarray
    t: np.ndarray
    values: dict[str, np.ndarray | None]
    ok: dict[str, np.ndarray]

    @property
    def nbytes(self) -> int:
        return self.t.nbytes + sum(v.nbytes for v in self.values.values() if v is not None)


def _vectors(column: pa.ChunkedArray | pa.Array, seg: np.ndarray, n: int) -> tuple[np.ndarray | None, np.ndarray]:
    """(N, D) values of a list column, and which episodes are usable: every frame present and of
    the column's most common width D (a frame of another width or a NULL frame makes its episode
    unusable, as does a column of no vectors at all)."""
    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if isinstance(arr, pa.ChunkedArray):  # combine_chunks of a ChunkedArray of lists
        arr = arr.chunk(0) if arr.num_chunks else pa.array([], arr.type)
    if pa.types.is_null(arr.type) or len(arr) == 0:
        return None, np.zeros(n, dtype=bool)
    present = arr.is_valid().to_numpy(zero_copy_only=False)
    offsets = arr.offsets.to_numpy()
    widths = np.diff(offsets)
    width = int(np.bincount(widths[present]).argmax()) if present.any() else 0
    if width == 0:
        return None, np.zeros(n, dtype=bool)
    good = present & (widths == width)
    ok = sg.reduce(np.minimum, good.astype(float), seg, n, 1.0) > 0
    flat = arr.values.to_numpy(zero_copy_only=False)
    if good.all() and offsets[0] == 0 and flat.size == width * len(arr):
        return flat.reshape(-1, width), ok
    x = np.full((len(arr), width), np.nan, dtype=flat.dtype if flat.dtype.kind == "f" else np.float64)
    rows = np.flatnonzero(good)
    x[rows] = flat[offsets[rows][:, None] + np.arange(width)]
    return x, ok


def _chunk(table: pa.Table, roles: tuple[str, ...]) -> Chunk:
    ep = table["episode_index"].to_numpy()
    starts = np.r_[True, ep[1:] != ep[:-1]] if ep.size else np.zeros(0, dtype=bool)
    seg = np.cumsum(starts) - 1
    n = int(starts.sum())
    values, ok = {}, {}
    for role in ROLES:
        if role in roles:
            values[role], ok[role] = _vectors(table[role], seg, n)
        else:
            values[role], ok[role] = None, np.zeros(n, dtype=bool)
    t = table["timestamp"].to_numpy(zero_copy_only=False).astype(np.float64)
    return Chunk(ep[starts], seg, t, values, ok)


def _check_order(ep: np.ndarray, frame: np.ndarray, last: tuple[int, int] | None, seen: set) -> None:
    if ep.size == 0:
        return
    if last is not None:
        ep, frame = np.r_[last[0], ep], np.r_[last[1], frame]
    step_ep = np.diff(ep)
    if (step_ep < 0).any() or ((step_ep == 0) & (np.diff(frame) < 0)).any():
        raise Unordered
    firsts = ep[np.r_[True, step_ep != 0]]
    if last is not None:
        firsts = firsts[1:]
    if seen.intersection(firsts.tolist()):
        raise Unordered  # an episode met again after another one
    seen.update(firsts.tolist())


def read_chunks(con: duckdb.DuckDBPyConnection, roles: tuple[str, ...], episodes: list[int] | None,
                ordered: bool = False, chunk_frames: int = CHUNK_FRAMES) -> Iterator[Chunk]:
    """Chunks of whole episodes from the ``steps`` view; raises Unordered (before or after some
    chunks) when the rows are not episode by episode in frame order and ``ordered`` is False."""
    sql = sqlfiles.render("frames", action="action" in roles, state="state" in roles,
                          filtered=episodes is not None, ordered=ordered)
    relation = con.sql(sql, params={"episodes": episodes}) if episodes is not None else con.sql(sql)
    batches = relation.to_arrow_reader(chunk_frames)
    pending: list[pa.RecordBatch] = []
    pending_rows, last, seen = 0, None, set()
    for batch in batches:
        if batch.num_rows == 0:
            continue
        ep = batch.column("episode_index").to_numpy()
        if not ordered:
            _check_order(ep, batch.column("frame_index").to_numpy(), last, seen)
        last = (int(ep[-1]), int(batch.column("frame_index")[batch.num_rows - 1].as_py()))
        pending.append(batch)
        pending_rows += batch.num_rows
        if pending_rows < chunk_frames:
            continue
        # Cut before the last episode of what is pending: it may go on in the next batch.
        table = pa.Table.from_batches(pending)
        episode = table["episode_index"].to_numpy()
        cut = int(np.searchsorted(episode, episode[-1], side="left"))
        if cut == 0:
            continue  # one episode longer than a chunk: keep gathering it
        yield _chunk(table.slice(0, cut), roles)
        rest = table.slice(cut)
        pending, pending_rows = rest.to_batches(), rest.num_rows
    if pending_rows:
        yield _chunk(pa.Table.from_batches(pending), roles)


def frames_for(chunk: Chunk, needs: tuple[str, ...], options: Options, constants: Constants,
               cache: dict, only: np.ndarray | None = None) -> tuple[Frames | None, np.ndarray]:
    """The Frames of the chunk's episodes usable for ``needs`` (and among ``only``), and which
    episodes those are. Metrics whose usable episodes are the same share one Frames (and so its
    derivatives); each role is converted to float64 once per chunk."""
    roles = tuple(r for r in ROLES if r in needs) or ("action",)
    usable = np.ones(chunk.ids.size, dtype=bool) if only is None else only.copy()
    for role in roles:
        usable &= chunk.ok[role] if chunk.values[role] is not None else False
    key = usable.tobytes()
    if key not in cache:
        if not usable.any():
            cache[key] = None
        else:
            full = cache.setdefault("float64", {})
            for role in ROLES:
                if role not in full and chunk.values[role] is not None:
                    full[role] = chunk.values[role].astype(np.float64)
            t, seg, arrays = chunk.t, chunk.seg, {r: full.get(r) for r in ROLES}
            if not usable.all():
                keep = usable[chunk.seg]
                t, seg = t[keep], (np.cumsum(usable) - 1)[chunk.seg[keep]]
                arrays = {r: None if x is None else sg.rows(x, keep) for r, x in arrays.items()}
            cache[key] = Frames(t, arrays["action"], arrays["state"], seg, int(usable.sum()), options, constants)
    return cache[key], usable


def moments(chunk: Chunk, cache: dict | None = None) -> dict[str, list]:
    """Per episode and dimension of each role: finite count, min, max, mean and the sum of squared
    deviations from that mean (Chan et al.'s pairwise-combinable form), as list rows. ``cache``
    is run_metrics' (its float64 copies are reused)."""
    out = {}
    n = chunk.ids.size
    full = (cache or {}).get("float64", {})
    for role in ROLES:
        x = chunk.values[role]
        if x is None:
            for m in MOMENTS:
                out[moment_column(role, m)] = [None] * n
            continue
        x = full[role] if role in full else x.astype(np.float64)
        finite = np.isfinite(x)
        every = bool(finite.all())  # the usual case: no masking needed
        count = sg.total(finite.astype(np.float64), chunk.seg, n)
        zeroed = x if every else np.where(finite, x, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = sg.total(zeroed, chunk.seg, n) / count
            deviation = (zeroed - mean[chunk.seg]) ** 2
            m2 = sg.total(deviation if every else np.where(finite, deviation, 0.0), chunk.seg, n)
        low = sg.reduce(np.fmin, x if every else np.where(finite, x, np.inf), chunk.seg, n)
        high = sg.reduce(np.fmax, x if every else np.where(finite, x, -np.inf), chunk.seg, n)
        for m, v in zip(MOMENTS, (count, low, high, mean, m2), strict=True):
            rows = v.tolist()
            out[moment_column(role, m)] = [r if chunk.ok[role][i] else None for i, r in enumerate(rows)]
    return out


def _column(values: np.ndarray, usable: np.ndarray, vector: bool) -> list:
    """One metric's per-episode values back onto every episode of the chunk: NULL where the
    episode was unusable or the value is not finite."""
    out: list = [None] * usable.size
    rows = np.flatnonzero(usable)
    values = np.asarray(values, dtype=np.float64)
    if vector:
        finite = np.all(np.isfinite(values.reshape(len(rows), -1)), axis=1) if len(rows) else []
        for i, row in enumerate(rows):
            if finite[i]:
                out[row] = values[i].tolist()
    else:
        for i, row in enumerate(rows):
            if np.isfinite(values[i]):
                out[row] = float(values[i])
    return out


def run_metrics(chunk: Chunk, metrics: list[Macro], options: Options, constants: Constants,
                only: np.ndarray | None = None, cache: dict | None = None) -> dict[str, list]:
    """Every metric's values on one chunk, name -> one entry per episode of the chunk (None for
    NULL). ``only`` (E,) restricts the work to some of the chunk's episodes (the others get None).
    ``cache`` holds what the chunk's metrics share (float64 copies, Frames and their derivatives)."""
    out: dict[str, list] = {}
    cache = {} if cache is None else cache
    for m in metrics:
        frames, usable = frames_for(chunk, m.args, options, constants, cache, only)
        values = m.kernel(frames) if frames is not None else np.empty((0,))
        out[m.name] = _column(values, usable, m.table == "episode_features")
    return out
