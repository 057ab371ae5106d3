"""Materialise ``episode_metrics.parquet`` incrementally.

A column is reused while its key (the macro's version and the hash of the code that computes it)
is unchanged; an episode's row is reused while the files it came from are unchanged
(``source_key``). So an unchanged dataset recomputes nothing, an edited definition recomputes
that column for every episode (and says why), and a new episode file computes that episode only.

SQL macros run in one DuckDB pass per view they read (``sql/analyzer_pass.sql``). Python metrics
run on the frames DuckDB streams flat (``calibra.engine.kernels``): first those that need nothing
dataset-wide, together with every episode's per-dimension moments; the moments of all episodes
then give the dataset's ranges (``dataset_constants``); last the ``relative`` metrics, over the
chunks kept from the first pass where they fit in CACHE_BYTES, else over a second read.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from itertools import groupby
from pathlib import Path
from typing import TYPE_CHECKING

import duckdb

from calibra.adapters.base import FILES_PER_QUERY, file_groups
from calibra.engine import bootstrap, catalog, kernels, memory
from calibra.engine import workspace as ws
from calibra.engine.macros import PYTHON_VIEW, Macro
from calibra.errors import CalibraError
from calibra.lazy import np, pa, pq
from calibra.metrics.frames import DEFAULT_JERK_SIGMA, Constants, Options

if TYPE_CHECKING:
    import polars as pl

STATE_KEY = "calibra.materialisation"
SOURCE_KEY = "_source_key"
CLOCK_VIEW = "step_intervals"  # SQL macros over it run per chunk of the frames pass
# Decoded chunks kept between the two Python passes, so a cold audit reads the frames once.
CACHE_BYTES = 64 * 2**20  # beyond, reading the frames again costs less than holding them
# Threads computing Python metrics, one per core (at most four: beyond, DuckDB's reading is the limit).
WORKERS = max(1, min(4, os.cpu_count() or 1))
# Frames per query of the SQL macros over the clock: few queries, and a few MB of clock each
# (262144 held 35 MB more at the pass's peak than 65536, for no measurable time).
CLOCK_FRAMES = 65536


@dataclass
class Materialisation:
    """What a run computed and what it reused, and why, for reports to say."""

    reused_columns: list[str] = field(default_factory=list)
    recomputed_columns: list[str] = field(default_factory=list)
    reasons: dict[str, str] = field(default_factory=dict)  # recomputed column -> why
    computed_episodes: int = 0
    reused_episodes: int = 0
    dropped_episodes: int = 0
    passes: int = 0
    engine: str = "embedded"  # or "ray": where the per-episode passes ran

    def as_dict(self) -> dict:
        return {**self.__dict__, "reasons": dict(self.reasons)}


def _periods(folder: Path, info: dict) -> dict[int, float] | None:
    """episode -> 1 / its own rate, where the episodes run at different rates (else None: one period)."""
    if not info.get("rates_differ"):
        return None
    t = pq.read_table(folder / ws.EPISODES_PARQUET, columns=["episode_index", "fps"])
    return {int(e): 1.0 / r if r else float("nan")
            for e, r in zip(t["episode_index"].to_pylist(), t["fps"].to_pylist(), strict=True)}


def _previous(path: Path):
    import polars as pl  # imported on use: the warm path never materialises

    if not path.exists():
        return None, {}
    try:
        return pl.read_parquet(path), ws.read_parquet_metadata(path, STATE_KEY) or {}
    except Exception:  # a damaged table is rebuilt, never fatal
        return None, {}


def _run_sql_pass(con, view: str, metrics: list[Macro], episodes: list[int] | None) -> pl.DataFrame:
    import polars as pl

    sql = catalog.render("analyzer_pass", view=view, metrics=metrics, filtered=episodes is not None)
    return pl.from_arrow(con.sql(sql, params={"episodes": episodes} if episodes is not None else {}).to_arrow_table())


def _key(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def options_of(info: dict) -> Options:
    return Options(fps=float(info["fps"] or 0), gripper_dims=tuple(int(d) for d in info.get("gripper_dims") or []),
                   jerk_sigma=float(info["options"].get("sigma_limit") or DEFAULT_JERK_SIGMA))


def _python_frame(ids: list[int], columns: dict[str, list], metrics: list[Macro],
                  moments: bool = False) -> pl.DataFrame:
    """Per-episode results (each a list of kernels.Column, chunk by chunk) as a table with a
    column for every metric (and the moments). Takes the parts out of ``columns`` as it goes, so
    only one column is held twice at a time."""
    import polars as pl

    vector = {m.name: m.table == "episode_features" for m in metrics}
    if moments:
        vector.update({name: True for name in kernels.MOMENT_COLUMNS})
    arrays = {"episode_index": pa.array(ids, pa.int64())}
    for name, is_vector in vector.items():
        parts = columns.pop(name, None) or [kernels.Column(np.full((len(ids), 0) if is_vector else len(ids), np.nan),
                                                     np.zeros(len(ids), dtype=bool))]
        arrays[name] = kernels.Column.to_arrow(parts, is_vector)
    return pl.from_arrow(pa.table(arrays))


class _Spill:
    """The per-chunk vector results (signatures, per-dimension moments), written to an unnamed
    scratch file in the workspace as they come and mapped back when the table is built: held in
    memory they grew the frames pass's peak with the episodes (the 448-value signature 35 MB,
    the moments 22 MB at 20,000 episodes)."""

    def __init__(self, folder: Path | None):
        import tempfile

        self.file = tempfile.TemporaryFile(dir=folder)  # unlinked at once: nothing to clean up

    def keep(self, column: kernels.Column) -> kernels.Column:
        if column.values.ndim != 2 or not column.values.size:
            return column
        values = np.ascontiguousarray(column.values)
        offset = self.file.seek(0, os.SEEK_END)
        self.file.write(values.tobytes())
        self.file.flush()
        mapped = np.memmap(self.file, dtype=values.dtype, mode="r", offset=offset, shape=values.shape)
        return kernels.Column(mapped, column.valid, column.strict)


class PythonPass:
    """The per-chunk metrics over some episodes (Python metrics, and SQL macros over the
    step_intervals clock): one read of the frames, chunk by chunk."""

    def __init__(self, con, roles: tuple[str, ...], options: Options, periods: dict[int, float] | None = None,
                 engine=None, folder: Path | None = None, info: dict | None = None):
        self.con, self.roles, self.options = con, roles, options
        self.periods = periods  # episode -> its own period, where the episodes run at different rates
        self.engine, self.folder, self.info = engine, folder, info  # a RayEngine runs the passes as tasks
        self.kept: list[kernels.Chunk] | None = None if engine else []  # a task's chunks stay in its worker
        self._size = 0
        self.extra: tuple[str, ...] = ()
        self._local = threading.local()  # one DuckDB cursor per thread: a connection is not shared

    def cursor(self):
        if not hasattr(self._local, "cursor"):
            self._local.cursor = catalog.prepare(self.con.cursor())  # a cursor does not inherit SET
        return self._local.cursor

    def chunks(self, episodes: list[int] | None):
        try:
            yield from self._read(episodes, ordered=False)
        except kernels.Unordered:
            self.kept, self._size = [], 0
            yield None  # tells the caller to drop what it gathered
            yield from self._read(episodes, ordered=True)

    def scans(self) -> list[dict] | None:
        """The steps view's files in groups of FILES_PER_QUERY, each group read by a query of its
        own; None (one query over the view) for few files, or files whose schemas differ (a
        group might then lack a column that only the whole set binds)."""
        files = self.info["steps"]["files"] if self.info else []
        if len(files) <= FILES_PER_QUERY or self.info["steps"].get("union_by_name", True):
            return None
        context = catalog.view_context(self.folder, self.info)
        return [{**context, "files": group} for group in file_groups(files, FILES_PER_QUERY)]

    def _read(self, episodes, ordered):
        for chunk in kernels.read_chunks(self.con, self.roles, episodes, ordered=ordered, extra=self.extra,
                                         scans=self.scans()):
            if self.kept is not None:
                self._size += chunk.nbytes
                if self._size <= CACHE_BYTES:
                    self.kept.append(chunk)
                else:
                    self.kept = None  # too large to keep: the relative pass reads again
            yield chunk

    def run(self, episodes: list[int] | None, everyone: list[Macro], dirty_only: list[Macro],
            dirty: set[int], constants: Constants, with_moments: bool,
            chunks=None) -> tuple[list[int], dict[str, list]]:
        """``everyone`` on every episode read, ``dirty_only`` (and the moments) on ``dirty`` ones.

        Chunks are computed on a few threads while DuckDB reads the next ones. numpy releases the
        GIL only inside its larger loops, so on chunk-sized arrays this gains little (3% on the
        2-core benchmark machine) but never costs; at most two chunks per thread are in flight,
        which bounds the memory.
        """
        ids, columns = [], {}
        in_flight: deque = deque()
        sql_everyone = [m for m in everyone if not m.is_python]
        sql_dirty = [m for m in dirty_only if not m.is_python]
        everyone = [m for m in everyone if m.is_python]
        dirty_only = [m for m in dirty_only if m.is_python]
        needs = {a for metric in sql_everyone + sql_dirty for a in metric.args}
        self.extra = ("camera_timestamps",) if "camera_timestamps" in needs else ()
        clocks: list[kernels.Chunk] = []  # chunks whose SQL macros are still to run

        spill = _Spill(self.folder)

        def collect(future_and_chunk):
            future, chunk = future_and_chunk
            ids.extend(chunk.ids.tolist())
            for name, column in future.result().items():
                columns.setdefault(name, []).append(spill.keep(column))

        def run_clocks():
            # The SQL macros over the clock, a few chunks to a query, on this thread: DuckDB's
            # own threads then do not compete with a query per worker (a futex storm, measured).
            if clocks and (sql_everyone or sql_dirty):
                group = kernels.Chunk.join(clocks)
                period = 1.0 / self.options.fps if self.options.fps else float("nan")
                if self.periods is not None:
                    period = np.array([self.periods.get(int(e), np.nan) for e in group.ids])
                found = kernels.run_sql_metrics(group, sql_everyone + sql_dirty, self.cursor(), period)
                only = np.isin(group.ids, list(dirty))
                for metric in sql_everyone + sql_dirty:
                    column = found[metric.name]
                    columns.setdefault(metric.name, []).append(column if metric in sql_everyone
                                                               else column.masked(only))
            clocks.clear()

        with ThreadPoolExecutor(max_workers=WORKERS) as pool:
            for chunk in self.chunks(episodes) if chunks is None else chunks:
                if chunk is None:  # the frames came unordered: what was gathered is void
                    for future, _ in in_flight:
                        future.cancel()
                    in_flight.clear()
                    clocks.clear()
                    ids, columns = [], {}
                    continue
                in_flight.append((pool.submit(self.compute, chunk, everyone, dirty_only, dirty, constants,
                                              with_moments), chunk))
                clocks.append(chunk)
                if sum(c.t.size for c in clocks) >= CLOCK_FRAMES:
                    run_clocks()
                while len(in_flight) > 2 * WORKERS:
                    collect(in_flight.popleft())
            run_clocks()
            while in_flight:
                collect(in_flight.popleft())
        return ids, columns

    def frame(self, episodes: list[int] | None, everyone: list[Macro], dirty_only: list[Macro], dirty: set[int],
              constants: Constants, with_moments: bool, frame_metrics: list[Macro], chunks=None) -> pl.DataFrame:
        """run() as a table with a column per metric of ``frame_metrics`` (and the moments where
        ``with_moments``): here, or shard by shard on the engine's workers."""
        if self.engine is not None and chunks is None:
            new = self.engine.frame(self.con, self.folder, self.info, self.options, self.periods, episodes, everyone,
                                    dirty_only, dirty, constants, with_moments, frame_metrics)
            if new is not None:
                return new
        ids, columns = self.run(episodes, everyone, dirty_only, dirty, constants, with_moments, chunks=chunks)
        memory.release()  # the chunks' and the metrics' temporaries
        table = _python_frame(ids, columns, frame_metrics, moments=with_moments)
        memory.release()  # the per-chunk parts, now one column each (70 MB at 20,000 episodes)
        return table

    def compute(self, chunk, everyone, dirty_only, dirty, constants, with_moments) -> dict[str, kernels.Column]:
        shared: dict = {}  # float64 copies and Frames, for every metric of this chunk
        out = kernels.run_metrics(chunk, everyone, self.options, constants, cache=shared)
        if dirty_only or with_moments:
            only = np.isin(chunk.ids, list(dirty))
            if dirty_only:
                out.update(kernels.run_metrics(chunk, dirty_only, self.options, constants, only, cache=shared))
            if with_moments:
                for name, column in kernels.moments(chunk, shared).items():
                    out[name] = column.masked(only)
        return out


def constants_from_moments(table: pl.DataFrame) -> dict:
    """The dataset's per-dimension range, mean and population std, combined from every
    episode's moments (Chan et al.: exact, and independent of the order of the episodes)."""
    out = {}
    for role in kernels.ROLES:
        cols = {m: _moment_rows(table[kernels.moment_column(role, m)]) for m in kernels.MOMENTS}
        width = cols["count"][1]
        rows = cols["count"][0]  # episodes whose moments are there, at the role's widest width
        if width == 0 or not rows.any():
            out.update({f"{role}_{k}": None for k in ("low", "high", "mean", "std")})
            continue
        count, low, high, mean, m2 = (cols[m][2][rows] for m in kernels.MOMENTS)
        total = count.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            weighted = np.where(count > 0, mean, 0.0)
            grand = (count * weighted).sum(axis=0) / total
            spread = np.where(count > 0, m2 + count * (weighted - grand) ** 2, 0.0).sum(axis=0)
            std = np.sqrt(spread / total)
        finite = total > 0
        out[f"{role}_low"] = np.where(finite, low.min(axis=0), np.nan).tolist()
        out[f"{role}_high"] = np.where(finite, high.max(axis=0), np.nan).tolist()
        out[f"{role}_mean"] = grand.tolist()
        out[f"{role}_std"] = std.tolist()
    return out


def _moment_rows(column: pl.Series) -> tuple[np.ndarray, int, np.ndarray]:
    """A moment column as (episodes holding it at the column's widest width, that width,
    (episodes, width) float64 values): numpy from the Arrow buffers, not Python lists."""
    values, good, width = kernels.widest_rows(column.to_arrow())
    if values is None:
        return np.zeros(column.len(), dtype=bool), 0, np.empty((column.len(), 0))
    return good, width, values.astype(np.float64, copy=False)


def materialise(con: duckdb.DuckDBPyConnection, folder: Path, macros: dict[str, Macro], info: dict,
                on_step=None, engine=None) -> tuple[Materialisation, dict, pl.DataFrame]:
    """Bring ``episode_metrics.parquet`` up to date, then ``dataset_metrics.parquet``. The file
    holds every macro's column, scalars and vector features alike; the episode_metrics and
    episode_features views show the two kinds apart.

    Args:
        con: a catalog connection with the landing views defined.
        folder: the dataset's workspace folder.
        macros: the registry (name -> Macro).
        info: dataset.json; a change of columns, options or fps makes every value stale.
        on_step: called with a description of each pass.
        engine: a calibra.engine.distributed.RayEngine to run the per-episode passes as tasks;
            None runs them here.

    Returns:
        What was computed and reused, the dataset constants (ranges, means, stds, options), and
        the per-episode table as written.
    """
    import polars as pl  # imported on use: the warm path never materialises

    report = Materialisation(engine="ray" if engine is not None else "embedded")
    episodes = pl.from_arrow(pq.read_table(folder / ws.EPISODES_PARQUET,
                                           columns=["episode_index", "source_key", "n_frames"]))
    current = episodes.select("episode_index", pl.col("source_key").alias(SOURCE_KEY))
    # What every value depends on besides the episode's own files (which source_key covers) and
    # its macro's own code (which each column's key covers): the engine code that feeds them.
    context = _key([info["steps"]["columns"], info["options"], info["fps"], info.get("gripper_dims"),
                    info.get("rates_differ", False), kernels.ENGINE_HASH])
    path = folder / ws.EPISODE_METRICS_PARQUET
    result, constants, changed = _materialise_table(con, path, macros, current, context, info, report, on_step,
                                                    engine)
    if changed or not (folder / ws.DATASET_METRICS_PARQUET).exists():
        write_dataset_metrics(folder, result, {n: m for n, m in macros.items() if m.table == "episode_metrics"})
    return report, constants, result


def _materialise_table(con, path: Path, macros: dict[str, Macro], current: pl.DataFrame, context: str,
                       info: dict, report: Materialisation, on_step, engine=None):
    import polars as pl

    previous, state = _previous(path)
    if previous is not None and (state.get("context") != context or "keys" not in state):
        previous, state = None, {}  # other columns, options or engine code: nothing previous applies
    keys = state.get("keys", {})

    if previous is not None:
        unchanged = current.join(previous.select("episode_index", SOURCE_KEY), on=["episode_index", SOURCE_KEY])
        kept_ids = set(unchanged["episode_index"].to_list())
        dropped = previous.height - previous.join(current, on="episode_index").height
    else:
        kept_ids, dropped = set(), 0
    all_ids = current["episode_index"].to_list()
    dirty = sorted(set(all_ids) - kept_ids)
    report.reused_episodes, report.computed_episodes, report.dropped_episodes = len(kept_ids), len(dirty), dropped
    old = previous.filter(pl.col("episode_index").is_in(list(kept_ids))) if previous is not None else None

    def why_stale(m: Macro, dataset_changed: bool) -> str | None:
        if previous is None:
            return "no earlier table" if not path.exists() else "first run with these options or this engine"
        if m.name not in previous.columns or m.name not in keys:
            return "new metric"
        version, _, code = keys[m.name].partition(":")
        if int(version) != m.version:
            return f"version {version} -> {m.version}"
        if code != m.code_hash:
            return (f"its definition changed ({m.path.name}: code {code[:8]} -> {m.code_hash[:8]}) "
                    "without a version bump")
        if m.relative and dataset_changed:
            return "the dataset's ranges changed"
        return None

    parts: dict[str, pl.DataFrame] = {}  # column -> (episode_index, column) for every episode

    def split(group: list[Macro], dataset_changed: bool):
        stale, fresh = [], []
        for m in group:
            reason = why_stale(m, dataset_changed)
            (stale if reason else fresh).append(m)
            if reason:
                report.reasons[m.name] = reason
        report.recomputed_columns += [m.name for m in stale]
        report.reused_columns += [m.name for m in fresh]
        return stale, fresh

    def keep_old(names: list[str]) -> pl.DataFrame | None:
        return old.select("episode_index", *names) if old is not None and names else None

    def merge(new: pl.DataFrame | None, names: list[str], reuse: list[str]) -> None:
        """Columns ``names`` computed for every episode in ``new``; ``reuse`` old rows + new rows."""
        for name in names:
            parts[name] = new.select("episode_index", name)
        if reuse:
            frame = keep_old(reuse)
            if new is not None and new.height:
                fresh_rows = new.filter(pl.col("episode_index").is_in(dirty)).select("episode_index", *reuse)
                frame = pl.concat([frame, fresh_rows.cast(frame.schema)], how="vertical_relaxed") \
                    if frame is not None else fresh_rows
            for name in reuse:
                parts[name] = frame.select("episode_index", name)

    # SQL macros over the clock run per chunk with the Python metrics (below); others, one DuckDB
    # pass per view.
    sql = [m for m in macros.values() if m.view not in (PYTHON_VIEW, CLOCK_VIEW)]
    view_of = lambda m: m.view  # noqa: E731
    for view, group in groupby(sorted(sql, key=view_of), key=view_of):
        stale, fresh = split(list(group), bool(dirty or dropped))
        if stale:
            if on_step:
                on_step(f"{view}: computing {', '.join(m.name for m in stale)} for every episode")
            merge(_run_sql_pass(con, view, stale, None), [m.name for m in stale], [])
            report.passes += 1
        if fresh:
            new = None
            if dirty:
                if on_step:
                    on_step(f"{view}: computing {len(dirty)} new or changed episodes")
                new = _run_sql_pass(con, view, fresh, dirty)
                report.passes += 1
            merge(new, [], [m.name for m in fresh])

    # Python metrics: first what needs nothing dataset-wide, with the moments; then the rest.
    python = [m for m in macros.values() if m.view == PYTHON_VIEW]
    clock = [m for m in macros.values() if m.view == CLOCK_VIEW]
    options = options_of(info)
    # both roles: the moments
    runner = PythonPass(con, kernels.ROLES, options, _periods(path.parent, info), engine, path.parent, info)
    absolute = [m for m in python if not m.relative] + [m for m in clock if not m.relative]
    relative = [m for m in python if m.relative]
    if any(m.relative for m in clock):
        raise CalibraError("a SQL macro over step_intervals cannot be relative: read dataset_constants instead")
    stale, fresh = split(absolute, False)
    read_all = bool(stale) or previous is None
    # Where every episode is read anyway, the relative metrics run in the same pass over the ranges
    # the dataset is expected to have (the last run's, else meta/stats.json's); kept only if the
    # measured ranges turn out the same, bit for bit (else they run again over a second read).
    guess = _expected_ranges(state, info) if read_all and relative else None
    if guess is not None:
        runner.kept = None  # nothing to keep for a second pass, unless the guess proves wrong
    speculative = None
    if stale or dirty:
        if on_step:
            on_step(f"frames: computing {', '.join(m.name for m in stale) or f'{len(dirty)} new or changed episodes'}")
        new = runner.frame(None if read_all else dirty, stale + (relative if guess else []), fresh,
                           set(dirty), guess or Constants(), True, python + clock)
        report.passes += 1
        merge(new, [m.name for m in stale], [m.name for m in fresh] + kernels.MOMENT_COLUMNS)
        speculative = new if guess else None
    else:
        runner.kept = None
        merge(None, [], [m.name for m in fresh] + kernels.MOMENT_COLUMNS)

    current = current.sort("episode_index")
    moments = pl.DataFrame([_aligned(current["episode_index"], parts[name], name) for name in kernels.MOMENT_COLUMNS])
    dataset = {**constants_from_moments(moments), "fps": options.fps,
               "gripper_dims": [d + 1 for d in options.gripper_dims], "jerk_sigma": options.jerk_sigma}
    ranges_key = _key([dataset[k] for k in ("fps", "gripper_dims", "jerk_sigma", "action_low", "action_high",
                                            "state_low", "state_high")])
    dataset_changed = bool(dirty or dropped) or state.get("constants") != ranges_key

    stale_rel, fresh_rel = split(relative, dataset_changed)
    k = _constants(dataset)
    if stale_rel and speculative is not None and _same_ranges(guess, k):
        merge(speculative, [m.name for m in stale_rel], [])
    elif stale_rel:
        if on_step:
            on_step(f"frames: computing {', '.join(m.name for m in stale_rel)} over the dataset's ranges")
        if runner.kept is not None and read_all:
            kept, runner.kept = runner.kept, None
            new = runner.frame(None, stale_rel, [], set(), k, False, python, chunks=kept)
        else:
            runner.kept = None
            new = runner.frame(None, stale_rel, [], set(), k, False, python)
            report.passes += 1
        merge(new, [m.name for m in stale_rel], [])
    if fresh_rel:  # only where no episode changed (else every relative column is stale): old rows
        merge(None, [], [m.name for m in fresh_rel])
    runner.kept = None

    table = pl.concat([current, moments, pl.DataFrame([_aligned(current["episode_index"], parts[m.name], m.name)
                                                       for m in macros.values()])], how="horizontal")
    del moments
    changed = bool(report.recomputed_columns or dirty or dropped or previous is None)
    if changed:
        ws.write_parquet(path, table.to_arrow(), {STATE_KEY: {  # in episode order, as ``current``
            "keys": {m.name: m.key for m in macros.values()}, "context": context, "constants": ranges_key,
            "ranges": {f"{r}_{e}": dataset[f"{r}_{e}"] for r in kernels.ROLES for e in ("low", "high")}}})
        memory.release()  # the Parquet writer's buffers
    return table, dataset, changed


def _aligned(ids: pl.Series, part: pl.DataFrame, name: str) -> pl.Series:
    """Column ``name`` of ``part`` (episode_index, name) in the order of ``ids``, NULL where absent.
    Usually ``part`` holds every episode, sorted: then its column as it is, without a join (each
    join of the per-episode table copied its list columns, 1 GB at 20,000 episodes)."""
    import polars as pl

    if not part["episode_index"].is_sorted():
        part = part.sort("episode_index")  # a copy of the column: only where needed
    if part.height == ids.len() and (part["episode_index"] == ids).all():
        return part[name]
    return pl.DataFrame({"episode_index": ids}).join(part, on="episode_index", how="left")[name]


def _constants(ranges: dict) -> Constants:
    return Constants(*(None if ranges.get(f"{r}_{e}") is None else np.asarray(ranges[f"{r}_{e}"], dtype=np.float64)
                       for r in kernels.ROLES for e in ("low", "high")))


def _same_ranges(a: Constants, b: Constants) -> bool:
    pairs = [(a.action_low, b.action_low), (a.action_high, b.action_high),
             (a.state_low, b.state_low), (a.state_high, b.state_high)]
    return all((x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
               for x, y in pairs)


def _expected_ranges(state: dict, info: dict) -> Constants | None:
    """The ranges the dataset should have: the last materialisation's, else its meta/stats.json."""
    if state.get("ranges"):
        return _constants(state["ranges"])
    declared = (info.get("declared") or {}).get("stats") or {}
    ranges = {}
    for role in kernels.ROLES:
        stats = declared.get(role) or {}
        if stats.get("min") is not None and stats.get("max") is not None:
            ranges[f"{role}_low"], ranges[f"{role}_high"] = stats["min"], stats["max"]
    return _constants(ranges) if ranges else None


def _nullable(values) -> pa.Array:
    values = np.asarray(values, dtype=np.float64)
    return pa.array(values, pa.float64(), mask=~np.isfinite(values))


def write_dataset_metrics(folder: Path, metrics: pl.DataFrame, macros: dict[str, Macro]) -> None:
    import polars as pl

    rows = {"metric": [], "mean": [], "ci_low": [], "ci_high": [], "n_episodes": [], "version": []}
    columns = []
    for m in macros.values():
        values = metrics[m.name].cast(pl.Float64).to_numpy() if m.name in metrics.columns else np.array([])
        columns.append(values[np.isfinite(values)])
    intervals = bootstrap.mean_intervals(columns)
    for m, values, (mean, low, high) in zip(macros.values(), columns, intervals, strict=True):
        for k, v in zip(rows, (m.name, mean, low, high, int(values.size), m.version), strict=True):
            rows[k].append(v)
    table = pa.table({
        "metric": pa.array(rows["metric"], pa.string()),
        # NULL, not NaN, where no episode defines the metric: SQL's NULL rules then apply.
        "mean": _nullable(rows["mean"]),
        "ci_low": _nullable(rows["ci_low"]),
        "ci_high": _nullable(rows["ci_high"]),
        "n_episodes": pa.array(rows["n_episodes"], pa.int64()),
        "version": pa.array(rows["version"], pa.int32()),
    })
    ws.write_parquet(folder / ws.DATASET_METRICS_PARQUET, table)
