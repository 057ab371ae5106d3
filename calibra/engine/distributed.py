"""--engine ray: the per-episode metrics of a pass as Ray tasks, one per shard of whole episodes.

Each task defines the dataset's landing views on a DuckDB of its own (the same views and macros
as the embedded engine, over the same Parquet), runs the materialiser's pass over its episodes
and writes its share of the per-episode table as Parquet under a temporary name; the driver
reads the shares, and the dataset-level steps (intervals, outliers, near-duplicates, flags) then
run in one DuckDB over the per-episode table, as without Ray. Ray retries a task whose worker
dies; a share is renamed into place only when complete, so a retried task never meets half of one.
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from calibra.adapters.base import file_groups
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import np, pq

ENGINES = ("embedded", "ray")
SHARD_FRAMES = 250_000  # frames per task, at most: a few seconds of work, a few MB to send
SHARDS_PER_CPU = 2  # at least this many tasks per CPU of the cluster, so a slow one is not the whole pass
# Fault injection for the tests, read by the driver: the first task to find this file absent
# creates it and dies as a killed worker would (os._exit), so the test can watch Ray retry it.
FAULT_ENV = "CALIBRA_FAULT_KILL_FIRST_TASK"
_remote = None


def engine_of(name: str | None, address: str | None) -> RayEngine | None:
    """The engine asked for: None for the embedded one, a started RayEngine for ``ray``."""
    if name in (None, "embedded"):
        return None  # an address (CALIBRA_RAY_ADDRESS set for the cluster's jobs) applies to Ray only
    if name != "ray":
        raise BadInput(name, f"--engine is one of {', '.join(ENGINES)}")
    return RayEngine(address).start()


@dataclass
class RayEngine:
    address: str | None = None  # None: a local Ray (this machine's cores); "auto" or ray://host:port
    shards: int | None = None  # tasks per pass; default from the cluster's CPUs and the frames
    files_per_task: int = 500  # landing: footers and frame counts of this many files (or HDF5 demos) to a task
    tasks: list[dict] = field(default_factory=list)  # every task run: episodes, seconds, the worker's peak memory
    pass_seconds: list[float] = field(default_factory=list)  # each pass's wall time on the cluster
    mapped: int = 0  # landing's per-file tasks run (imap)

    def start(self) -> RayEngine:
        global _remote
        try:
            import ray
        except ImportError:
            raise BadInput("--engine ray", "needs Ray: pip install 'calibra-robotics[ray]'") from None
        if not ray.is_initialized():
            _reachable(self.address)
            try:
                ray.init(address=self.address, include_dashboard=False, log_to_driver=False,
                         configure_logging=False)
            except Exception as e:  # an unreachable address, or no cluster at "auto"
                where = self.address or "a local Ray"
                raise BadInput(where, f"Ray could not start or connect ({type(e).__name__}: "
                                      f"{str(e).splitlines()[0] if str(e) else 'no detail'})") from None
        if _remote is None:
            _remote = ray.remote(max_retries=3, retry_exceptions=False)(run_shard)
        return self

    def file_shards(self, items: list) -> list[list]:
        """Landing's per-file work cut into tasks of ``files_per_task`` files, in order."""
        return file_groups(items, max(1, self.files_per_task))

    def imap(self, function, shards: list[list]):
        """``function`` on each shard as a Ray task, the results yielded in order as they are needed
        (the driver holds one shard's results at a time)."""
        import ray

        task = ray.remote(max_retries=3, retry_exceptions=False)(_apply)
        refs = [task.remote(function, shard) for shard in shards]
        self.mapped += len(refs)
        for ref in refs:
            yield ray.get(ref)

    def map(self, function, shards: list[list]) -> list:
        """``function`` on each shard as a Ray task (here, where there is only one), results in order."""
        if len(shards) <= 1:
            return [function(shard) for shard in shards]
        return list(self.imap(function, shards))

    @staticmethod
    def cpus() -> int:
        import ray

        return max(1, int(ray.cluster_resources().get("CPU", 1)))

    def frame(self, con, folder: Path, info: dict, options, periods, episodes: list[int] | None,
              everyone, dirty_only, dirty: set[int], constants, with_moments: bool, frame_metrics):
        """What PythonPass.run followed by _python_frame gives, computed shard by shard on Ray."""
        import polars as pl
        import ray

        rows = con.sql("SELECT episode_index, n_frames, source_file FROM episodes ORDER BY episode_index").fetchall()
        wanted = set(episodes) if episodes is not None else None
        files_of = {e: f for e, _, f in rows}
        rows = [(e, n) for e, n, _ in rows if wanted is None or e in wanted]
        shards = split(rows, self.cpus(), self.shards)
        macro_root = str(next(iter(everyone or dirty_only or frame_metrics)).path.parents[1])
        names = ([m.name for m in everyone], [m.name for m in dirty_only], [m.name for m in frame_metrics])
        hashes = {m.name: m.code_hash for m in (*everyone, *dirty_only, *frame_metrics)}
        started = time.perf_counter()
        share_dir = folder / f".shards-{uuid.uuid4().hex[:8]}"
        share_dir.mkdir()
        try:
            fault = os.environ.get(FAULT_ENV)
            refs = [_remote.remote(str(folder), shard_info(info, shard, files_of), macro_root, names, hashes, shard,
                                   sorted(dirty & set(shard)), constants, with_moments, options, periods,
                                   str(share_dir / f"shard-{i:05d}.parquet"), fault)
                    for i, shard in enumerate(shards)]
            done = ray.get(refs)
            self.tasks.extend(done)
            frames = [pl.from_arrow(pq.read_table(t["path"])) for t in done]
        finally:
            shutil.rmtree(share_dir, ignore_errors=True)
        self.pass_seconds.append(time.perf_counter() - started)
        return pl.concat(frames, how="vertical_relaxed") if frames else None


def shard_info(info: dict, shard: list[int], files_of: dict[int, str | None]) -> dict:
    """dataset.json for a task: a LeRobot dataset's steps view over the files holding the shard's
    episodes only, so a task reads those files' footers, not every file of the dataset."""
    if info["format"] != "lerobot":
        return info  # converted frames: a few files in the workspace, read by every task
    root = Path(info["root"])
    wanted = {str(root / f) for e in shard for f in (files_of.get(e) or "").split(";") if f}
    files = [f for f in info["steps"]["files"] if f in wanted]
    if not files or len(wanted) != len(files):
        return info  # a path calibra cannot match: every file, as the embedded engine reads
    return {**info, "steps": {**info["steps"], "files": files}}


def _reachable(address: str | None, timeout_s: float = 3.0) -> None:
    """A host:port (or ray://host:port) that answers a TCP connection within ``timeout_s``: Ray's own
    client would retry an unreachable one for minutes."""
    if not address or address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s).close()
    except ValueError:
        raise BadInput(address, "is not auto, host:port or ray://host:port") from None
    except OSError as e:
        raise BadInput(address, f"cannot be reached ({e.strerror or type(e).__name__}): is the Ray head "
                                "running (ray start --head) and the port open?") from None


def _apply(function, shard):
    """A Ray task running any callable (a function, a partial) on one shard."""
    return function(shard)


def split(rows: list[tuple[int, int]], cpus: int, count: int | None = None) -> list[list[int]]:
    """Episodes (index, frames) in order cut into ``count`` shards of whole episodes with about
    equal frames; by default at least SHARDS_PER_CPU per CPU, none over SHARD_FRAMES unless one
    episode is."""
    total = sum(n for _, n in rows)
    if count is None:
        count = max(min(len(rows), SHARDS_PER_CPU * cpus), math.ceil(total / SHARD_FRAMES)) if rows else 0
    count = min(count, len(rows))
    if not count:
        return []
    bounds = np.cumsum([n for _, n in rows])
    cuts = np.searchsorted(bounds, np.arange(1, count) * total / count)
    shards, start = [], 0
    for cut in [*cuts.tolist(), len(rows)]:
        cut = max(cut, start + 1) if start < len(rows) else cut
        if cut > start:
            shards.append([e for e, _ in rows[start:cut]])
            start = cut
    return shards


def run_shard(folder: str, info: dict, macro_root: str, names, hashes: dict, shard: list[int], dirty: list[int],
              constants, with_moments: bool, options, periods, out: str,
              fault: str | None = None) -> dict:
    """One Ray task: the pass over ``shard``'s episodes, its share written to ``out``; returns the
    path with the task's frames, seconds and the worker's peak memory."""
    import resource

    import duckdb

    from calibra.engine import catalog, kernels
    from calibra.engine import macros as registry
    from calibra.engine.materialise import PythonPass, _python_frame

    _maybe_fault(fault)
    started = time.perf_counter()
    found = registry.scan(Path(macro_root))
    differ = [n for n, h in hashes.items() if n not in found or found[n].code_hash != h]
    if differ:
        raise RuntimeError(f"this worker's definition of {differ[0]} is not the driver's: install the same calibra "
                           "and macros on every node")
    con = catalog.prepare(duckdb.connect())
    try:
        catalog.define_landing(con, Path(folder), info, found)
        runner = PythonPass(con, kernels.ROLES, options, periods)
        runner.kept = None
        everyone, dirty_only, frame_metrics = ([found[n] for n in group] for group in names)
        ids, columns = runner.run(shard, everyone, dirty_only, set(dirty), constants, with_moments)
        frame = _python_frame(ids, columns, frame_metrics, with_moments)
    finally:
        con.close()
    ws.write_parquet(Path(out), frame.to_arrow())  # under a temporary name, then renamed
    return {"path": out, "episodes": len(shard), "seconds": time.perf_counter() - started,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def _maybe_fault(marker: str | None) -> None:
    if marker and not os.path.exists(marker):
        Path(marker).write_text("killed once\n")
        os._exit(1)
