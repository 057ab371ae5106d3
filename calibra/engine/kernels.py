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

from calibra import sqlfiles
from calibra.engine.macros import Macro
from calibra.lazy import np, pa
from calibra.metrics import segments as sg
from calibra.metrics.frames import Constants, Frames, Options

# Frames per chunk. On one thread 16k was the fastest (every Python metric over 1M frames of 14-D
# actions and states: 4.1 s of CPU at 16k, 4.3 s at 32k, 4.8 s at 4k, 5.4 s at 65k); in the audit,
# on two threads that meet at the GIL between numpy's calls, fewer and longer calls pay: in six
# alternating pairs of cold audits the frames pass took 4.21 s on average at 24k against 4.54 s
# at 16k, at 363-374 MB against 327-345 MB; 32k passed the 400 MB asked (395-411 MB)
# (experiments/memory_stages.py --chunk-frames; experiments/results/engine_settings/).
CHUNK_FRAMES = 24576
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
    frame: np.ndarray | None = None  # frame_index (N,)
    extra: dict[str, pa.Array] | None = None  # other columns, as read (camera_timestamps)

    @staticmethod
    def join(chunks: list[Chunk]) -> Chunk:
        """Consecutive chunks as one (the clock and the episode numbering; not the vectors)."""
        if len(chunks) == 1:
            return chunks[0]
        offsets = np.cumsum([0] + [c.ids.size for c in chunks[:-1]])
        extra = {name: pa.concat_arrays([c.extra[name] for c in chunks]) for name in (chunks[0].extra or {})}
        return Chunk(np.concatenate([c.ids for c in chunks]),
                     np.concatenate([c.seg + o for c, o in zip(chunks, offsets, strict=True)]),
                     np.concatenate([c.t for c in chunks]), {r: None for r in ROLES},
                     {r: np.zeros(0, dtype=bool) for r in ROLES}, np.concatenate([c.frame for c in chunks]), extra)

    def clock(self, period) -> pa.Table:
        """The chunk's rows as the step_intervals view has them: the SQL macros' input. ``period``
        is the dataset's, or an array of each episode's own."""
        n = self.t.size
        first = sg.first_in_episode(self.seg)
        dt = np.r_[np.nan, np.diff(self.t)] if n else np.zeros(0)
        cameras = (self.extra or {}).get("camera_timestamps")
        return pa.table({
            "episode_index": pa.array(self.ids[self.seg], pa.int64()),
            "frame_index": pa.array(self.frame, pa.int64()),
            "timestamp": pa.array(self.t, pa.float64()),
            "camera_timestamps": cameras if cameras is not None else pa.nulls(n, pa.list_(pa.float64())),
            "dt": pa.array(dt, pa.float64(), mask=first),  # NULL on each episode's first frame
            "period": pa.array(period[self.seg] if np.ndim(period) else np.full(n, period), pa.float64()),
        })

    @property
    def nbytes(self) -> int:
        return self.t.nbytes + sum(v.nbytes for v in self.values.values() if v is not None)


def list_rows(column: pa.Array, width: int | None) -> tuple[np.ndarray | None, np.ndarray, int | None]:
    """(N, D) values of one batch's list column (zero-copy where every frame has the width), which
    rows are usable (present and of the width), and the width: the one given, else the batch's
    most common. A NULL frame or one of another width is unusable; so is a column of no vectors."""
    n = len(column)
    if pa.types.is_null(column.type) or n == 0 or column.null_count == n:
        return None, np.zeros(n, dtype=bool), width
    offsets = column.offsets.to_numpy()
    widths = np.diff(offsets)
    present = column.is_valid().to_numpy(zero_copy_only=False) if column.null_count else np.ones(n, dtype=bool)
    if width is None:
        width = int(np.bincount(widths[present]).argmax())
    if width == 0:
        return None, np.zeros(n, dtype=bool), width
    good = present & (widths == width)
    flat = column.values.to_numpy(zero_copy_only=False)
    if good.all() and flat.size == width * n + offsets[0]:
        return flat[offsets[0]:].reshape(-1, width), good, width
    x = np.full((n, width), np.nan, dtype=flat.dtype if flat.dtype.kind == "f" else np.float64)
    rows = np.flatnonzero(good)
    x[rows] = flat[offsets[rows][:, None] + np.arange(width)]
    return x, good, width


def widest_rows(column: pa.Array) -> tuple[np.ndarray | None, np.ndarray, int]:
    """list_rows at the widest width among the column's present rows (those of another width are
    unusable): a per-episode vector column read back as a matrix."""
    present = column.is_valid().to_numpy(zero_copy_only=False) if len(column) else np.zeros(0, dtype=bool)
    width = int(np.diff(column.offsets.to_numpy())[present].max(initial=0)) if len(column) else 0
    return list_rows(column, width)


@dataclass
class _Frames:
    """Rows read so far and not yet given out: numpy columns, cut at episode boundaries."""

    ep: np.ndarray
    t: np.ndarray
    values: dict[str, np.ndarray | None]
    good: dict[str, np.ndarray]
    frame: np.ndarray
    extra: dict[str, pa.Array]

    @staticmethod
    def concat(pieces: list[_Frames]) -> _Frames:
        if len(pieces) == 1:
            return pieces[0]

        def join(arrays):
            return None if any(a is None for a in arrays) else np.concatenate(arrays)
        return _Frames(join([p.ep for p in pieces]), join([p.t for p in pieces]),
                       {r: join([p.values[r] for p in pieces]) for r in ROLES},
                       {r: join([p.good[r] for p in pieces]) for r in ROLES},
                       join([p.frame for p in pieces]),
                       {c: pa.concat_arrays([p.extra[c] for p in pieces]) for c in pieces[0].extra})

    def cut(self, a: int, b: int) -> _Frames:
        return _Frames(self.ep[a:b], self.t[a:b], {r: None if v is None else v[a:b] for r, v in self.values.items()},
                       {r: g[a:b] for r, g in self.good.items()}, self.frame[a:b],
                       {c: v.slice(a, b - a) for c, v in self.extra.items()})

    def chunk(self) -> Chunk:
        ep = self.ep
        starts = np.flatnonzero(sg.first_in_episode(ep))
        seg = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, ep.size]))
        ok = {r: (sg.reduce(np.minimum, g.astype(np.float64), seg, starts.size, 1.0) > 0) if self.values[r] is not None
              else np.zeros(starts.size, dtype=bool) for r, g in self.good.items()}
        return Chunk(ep[starts], seg, self.t, self.values, ok, self.frame, self.extra)


def _in_order(ep: np.ndarray, frame: np.ndarray, last: tuple[int, int] | None) -> bool:
    """Episodes non-decreasing and frames non-decreasing within each: then no episode comes back."""
    if last is not None and (ep[0] < last[0] or (ep[0] == last[0] and frame[0] < last[1])):
        return False
    step = ep[1:] - ep[:-1]
    return bool((step >= 0).all() and ((step != 0) | (frame[1:] >= frame[:-1])).all())


# Rows per batch DuckDB hands over: several chunks' worth, so a batch's overhead is paid rarely.
BATCH_ROWS = 131072


def _batches(con: duckdb.DuckDBPyConnection, roles: tuple[str, ...], episodes: list[int] | None, ordered: bool,
             rows: int, extra: tuple[str, ...], scans: list[dict] | None):
    """The frames as Arrow batches: from the ``steps`` view in one query, or one query per group
    of files (``scans``, each the steps view's context with some of its files). Sorted frames
    come from the one query: files read apart cannot be sorted together."""
    for scan in [None] if ordered or not scans else scans:
        sql = sqlfiles.render("frames", action="action" in roles, state="state" in roles, extra=extra,
                              filtered=episodes is not None, ordered=ordered, scan=scan is not None, **(scan or {}))
        relation = con.sql(sql, params={"episodes": episodes}) if episodes is not None else con.sql(sql)
        yield from relation.to_arrow_reader(rows)


def read_chunks(con: duckdb.DuckDBPyConnection, roles: tuple[str, ...], episodes: list[int] | None,
                ordered: bool = False, chunk_frames: int | None = None,
                extra: tuple[str, ...] = (), scans: list[dict] | None = None) -> Iterator[Chunk]:
    """Chunks of about ``chunk_frames`` frames of whole episodes from the ``steps`` view, or from
    its files a group at a time (``scans``), with the ``extra`` columns as Arrow arrays; raises
    Unordered (before or after some chunks) when the rows are not episode by episode in frame
    order and ``ordered`` is False."""
    chunk_frames = chunk_frames or CHUNK_FRAMES  # read at the call: experiments/memory_stages.py sets it
    pieces: list[_Frames] = []
    rows, last, widths = 0, None, {r: None for r in ROLES}
    for batch in _batches(con, roles, episodes, ordered, max(BATCH_ROWS, chunk_frames), extra, scans):
        if batch.num_rows == 0:
            continue
        ep, frame = batch.column("episode_index").to_numpy(), batch.column("frame_index").to_numpy()
        if not ordered and not _in_order(ep, frame, last):
            raise Unordered
        last = (int(ep[-1]), int(frame[-1]))
        values, good = {}, {}
        for role in ROLES:
            if role in roles:
                values[role], good[role], widths[role] = list_rows(batch.column(role), widths[role])
            else:
                values[role], good[role] = None, np.zeros(batch.num_rows, dtype=bool)
        t = batch.column("timestamp").to_numpy(zero_copy_only=False).astype(np.float64)
        others = {c: batch.column(c) for c in extra}
        pieces.append(_Frames(ep, t, values, good, frame, others))
        rows += batch.num_rows
        if rows < chunk_frames:
            continue  # DuckDB hands over a file at a time: gather until a chunk's worth
        pending = _Frames.concat(pieces)
        # Cut at the episode start nearest each multiple of chunk_frames; keep the last episode
        # back, it may go on in the next batch.
        starts = np.flatnonzero(sg.first_in_episode(pending.ep))
        tail = int(starts[-1])
        cuts = starts[np.searchsorted(starts, np.arange(chunk_frames, tail + 1, chunk_frames))]
        begin = 0
        for cut in [*np.unique(cuts).tolist(), tail]:
            if cut > begin:
                yield pending.cut(begin, cut).chunk()
                begin = cut
        pieces, rows = [pending.cut(begin, len(pending.ep))], len(pending.ep) - begin
    if rows:
        yield _Frames.concat(pieces).chunk()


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


@dataclass
class Column:
    """One chunk's values of a metric: (E,) or (E, k) float64 (a feature's float32 where its kernel
    says so), and which episodes hold one."""

    values: np.ndarray
    valid: np.ndarray
    strict: bool = True  # a value that is not finite is NULL (a metric); else kept (the moments)

    def masked(self, keep: np.ndarray) -> Column:
        return Column(self.values, self.valid & keep, self.strict)

    @staticmethod
    def to_arrow(parts: list[Column], vector: bool) -> pa.Array:
        """The parts end to end as one Arrow column: NULL where not valid or not finite."""
        if not vector:
            values = np.concatenate([p.values.reshape(-1) for p in parts]) if parts else np.empty(0)
            valid = np.concatenate([p.valid & (np.isfinite(p.values.reshape(-1)) | (not p.strict))
                                    for p in parts]) if parts else np.empty(0, dtype=bool)
            return pa.array(values, pa.float64(), mask=~valid)
        blocks = [p.values.reshape(len(p.valid), -1) for p in parts]
        masks = [p.valid & np.all(np.isfinite(rows), axis=1) if p.strict else p.valid
                 for p, rows in zip(parts, blocks, strict=True)]
        if not blocks:
            return pa.array([], pa.list_(pa.float64()))
        kind = pa.float32() if all(rows.dtype == np.float32 for rows in blocks) else pa.float64()
        if len({rows.shape[1] for rows in blocks}) == 1:  # the usual case: one copy of the values, not three
            rows, valid = (blocks[0], masks[0]) if len(blocks) == 1 else (np.concatenate(blocks), np.concatenate(masks))
            offsets = pa.array(np.arange(len(valid) + 1, dtype=np.int32) * rows.shape[1])
            return pa.ListArray.from_arrays(offsets, pa.array(rows.reshape(-1), kind), mask=pa.array(~valid))
        arrays = []
        for rows, valid in zip(blocks, masks, strict=True):
            offsets = pa.array(np.arange(len(valid) + 1, dtype=np.int32) * rows.shape[1])
            arrays.append(pa.ListArray.from_arrays(offsets, pa.array(rows.reshape(-1), kind),
                                                   mask=pa.array(~valid)))
        return pa.concat_arrays(arrays)


def moments(chunk: Chunk, cache: dict | None = None) -> dict[str, Column]:
    """Per episode and dimension of each role: finite count, min, max, mean and the sum of squared
    deviations from that mean (Chan et al.'s pairwise-combinable form). ``cache`` is
    run_metrics' (its float64 copies are reused)."""
    out = {}
    n = chunk.ids.size
    full = (cache or {}).get("float64", {})
    for role in ROLES:
        x = chunk.values[role]
        if x is None:
            for m in MOMENTS:
                out[moment_column(role, m)] = Column(np.full((n, 0), np.nan), np.zeros(n, dtype=bool), strict=False)
            continue
        x = full[role] if role in full else x.astype(np.float64)
        finite = np.isfinite(x)
        every = bool(finite.all())  # the usual case: no masking needed
        count = (np.repeat(sg.counts(chunk.seg, n).astype(np.float64)[:, None], x.shape[1], axis=1) if every
                 else sg.total(finite.astype(np.float64), chunk.seg, n))
        zeroed = x if every else np.where(finite, x, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = sg.total(zeroed, chunk.seg, n) / count
            deviation = (zeroed - sg.per_row(mean, chunk.seg)) ** 2
            m2 = sg.total(deviation if every else np.where(finite, deviation, 0.0), chunk.seg, n)
        low = sg.reduce(np.fmin, x if every else np.where(finite, x, np.inf), chunk.seg, n)
        high = sg.reduce(np.fmax, x if every else np.where(finite, x, -np.inf), chunk.seg, n)
        for m, v in zip(MOMENTS, (count, low, high, mean, m2), strict=True):  # inf / NaN: no finite value
            out[moment_column(role, m)] = Column(v, chunk.ok[role].copy(), strict=False)
    return out


def _column(values: np.ndarray, usable: np.ndarray, vector: bool) -> Column:
    """One metric's values on its usable episodes, back onto every episode of the chunk. A feature
    vector its kernel returns as float32 stays float32 (kept to the end of the pass and stored so);
    everything else is float64."""
    values = np.asarray(values)
    keep32 = vector and values.dtype == np.float32
    values = values if keep32 else values.astype(np.float64, copy=False)
    rows = np.flatnonzero(usable)
    width = values.reshape(len(rows), -1).shape[1] if vector and len(rows) else (0 if vector else None)
    full = np.full((usable.size, width) if vector else usable.size, np.nan, dtype=values.dtype)
    if len(rows):
        full[rows] = values.reshape(len(rows), -1) if vector else values
    return Column(full, usable.copy())


def run_sql_metrics(chunk: Chunk, metrics: list[Macro], cursor: duckdb.DuckDBPyConnection,
                    period) -> dict[str, Column]:
    """SQL macros over ``step_intervals`` run by DuckDB on one chunk's clock (``Chunk.clock``):
    the same macro and pass as over the whole view, without a window sorting every frame of the
    dataset (that held about 110 MB per million frames)."""
    cursor.register("chunk_step_intervals", chunk.clock(period))
    try:
        sql = sqlfiles.render("analyzer_pass", view="chunk_step_intervals", metrics=metrics, filtered=False)
        table = cursor.sql(sql).to_arrow_table()
    finally:
        cursor.unregister("chunk_step_intervals")
    row = {int(e): i for i, e in enumerate(table["episode_index"].to_numpy())}
    order = np.array([row.get(int(e), -1) for e in chunk.ids])
    out = {}
    for m in metrics:
        got = table[m.name].to_numpy(zero_copy_only=False).astype(np.float64) if table.num_rows else np.zeros(0)
        values = np.where(order >= 0, got[np.maximum(order, 0)] if got.size else np.nan, np.nan)
        out[m.name] = Column(values, order >= 0)
    return out


def run_metrics(chunk: Chunk, metrics: list[Macro], options: Options, constants: Constants,
                only: np.ndarray | None = None, cache: dict | None = None) -> dict[str, Column]:
    """Every metric's values on one chunk, name -> a Column over every episode of the chunk.
    ``only`` (E,) restricts the work to some of the chunk's episodes (the others get NULL).
    ``cache`` holds what the chunk's metrics share (float64 copies, Frames and their derivatives)."""
    out: dict[str, Column] = {}
    cache = {} if cache is None else cache
    for m in metrics:
        frames, usable = frames_for(chunk, m.args, options, constants, cache, only)
        values = m.kernel(frames) if frames is not None else np.empty((0,))
        out[m.name] = _column(values, usable, m.table == "episode_features")
    return out
