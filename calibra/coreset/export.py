"""Export a coreset as a LeRobot dataset: only the kept episodes, re-indexed from 0, meta/ and the
statistics rewritten, videos hard-linked (or copied) rather than re-encoded. A source of another
format (HDF5, RLDS, MCAP) is written from the steps view as LeRobot v3.0 (action, state, clock).

Codebase v2.1 (one Parquet and one video per episode) and v3.0 (chunked files; an episode's video
is a time range of a shared file, so v3.0 keeps the source's video files and their ranges). A v3.0
source with videos cannot become v2.1 without re-encoding video, which calibra never does.
"""

from __future__ import annotations

import json
import os
import shutil
from collections import defaultdict
from pathlib import Path

from calibra.adapters import canonical
from calibra.adapters import lerobot_layout as layout
from calibra.adapters.lerobot_videos import video_ranges
from calibra.engine import catalog
from calibra.engine import workspace as ws
from calibra.engine.open import Catalog
from calibra.errors import BadInput
from calibra.lazy import np, pa, pc, pq
from calibra.reports.query import fetch_rows, run_sql

VERSIONS = ("v2.1", "v3.0")
CHUNKS_SIZE = 1000
V21_VIDEO = "videos/chunk-{chunk:03d}/{key}/episode_{episode:06d}.mp4"
V30_DATA = "data/chunk-{chunk:03d}/file-{file:03d}.parquet"
V30_VIDEO = "videos/{key}/chunk-{chunk:03d}/file-{file:03d}.mp4"
V30_EPISODES = "meta/episodes/chunk-000/file-000.parquet"
NO_TASK = "task not recorded"


def _link(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:  # another file system, or links not allowed
        shutil.copy2(src, dst)


def _numeric_features(info: dict, table: pa.Table) -> list[str]:
    out = []
    for name, spec in (info.get("features") or {}).items():
        dtype = spec.get("dtype")
        if name in table.column_names and dtype not in layout.IMAGE_DTYPES and dtype != "string":
            t = table.schema.field(name).type
            base = t.value_type if pa.types.is_list(t) or pa.types.is_fixed_size_list(t) else t
            if pa.types.is_integer(base) or pa.types.is_floating(base) or pa.types.is_boolean(base):
                out.append(name)
    return out


def _values(column: pa.ChunkedArray) -> np.ndarray:
    """A numeric column as (frames, width) float64."""
    a = column.combine_chunks()
    if pa.types.is_list(a.type) or pa.types.is_fixed_size_list(a.type) or pa.types.is_large_list(a.type):
        flat = a.flatten().to_numpy(zero_copy_only=False).astype(np.float64)
        return flat.reshape(len(a), -1) if len(a) else flat.reshape(0, 1)
    return a.to_numpy(zero_copy_only=False).astype(np.float64).reshape(-1, 1)


# LeRobot v3.0 keeps these quantiles beside min / max / mean / std (quantile normalisation reads them).
QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def _stats(values: np.ndarray, quantiles: bool) -> dict:
    out = {"min": values.min(axis=0).tolist(), "max": values.max(axis=0).tolist(),
           "mean": values.mean(axis=0).tolist(), "std": values.std(axis=0).tolist(), "count": [int(len(values))]}
    if quantiles:
        out.update({name: np.quantile(values, q, axis=0).tolist() for name, q in QUANTILES.items()})
    return out


def _merge(per_episode: list[dict]) -> dict:
    """Dataset statistics from per-episode ones (pooled mean and variance)."""
    counts = np.array([s["count"][0] for s in per_episode], dtype=np.float64)
    means = np.array([s["mean"] for s in per_episode])
    stds = np.array([s["std"] for s in per_episode])
    total = counts.sum()
    mean = (counts[:, None] * means).sum(axis=0) / total
    var = (counts[:, None] * (stds ** 2 + (means - mean) ** 2)).sum(axis=0) / total
    out = {"min": np.min([s["min"] for s in per_episode], axis=0).tolist(),
           "max": np.max([s["max"] for s in per_episode], axis=0).tolist(),
           "mean": mean.tolist(), "std": np.sqrt(var).tolist(), "count": [int(total)]}
    # Quantiles do not pool exactly: the frame-weighted mean of the episodes', as LeRobot aggregates them.
    for name in QUANTILES:
        if name in per_episode[0]:
            out[name] = (counts[:, None] * np.array([s[name] for s in per_episode])).sum(axis=0) / total
            out[name] = out[name].tolist()
    return out


def _source_frames(root: Path, info_rows: list[dict], kept: list[int]):
    """(old episode index, its frames) for each kept episode, reading each source file once."""
    by_file: dict[str, list[int]] = defaultdict(list)
    for row in info_rows:
        if row["episode_index"] in kept:
            for f in (row["source_file"] or "").split(";"):
                by_file[f].append(row["episode_index"])
    frames: dict[int, list[pa.Table]] = defaultdict(list)
    for rel, episodes in sorted(by_file.items()):
        t = pq.read_table(root / rel)
        for ep in episodes:
            frames[ep].append(t.filter(pc.equal(t["episode_index"], ep)))
    for ep in kept:
        table = pa.concat_tables(frames[ep], promote_options="default")
        if "frame_index" in table.column_names:
            table = table.sort_by("frame_index")
        yield ep, table


def _steps_frames(cat: Catalog, kept: list[int], tasks: dict[str, int]):
    """(episode index, its frames as LeRobot columns) for a source that is not LeRobot, from steps."""
    task_of = {r["episode_index"]: r["task"] for r in run_sql(cat.con, "SELECT episode_index, task FROM episodes")
               .to_pylist()}
    for ep in kept:
        t = run_sql(cat.con, catalog.render("coreset/export_steps"), {"episode": ep})
        n = t.num_rows
        columns = {}
        for src, dst in (("action", "action"), ("state", "observation.state")):
            if t[src].null_count < n:
                values = _values(t[src]).astype(np.float32)
                columns[dst] = pa.FixedSizeListArray.from_arrays(pa.array(values.ravel()), values.shape[1])
        columns.update({
            "timestamp": pa.array(t["timestamp"].to_numpy().astype(np.float32)),
            "frame_index": pa.array(t["frame_index"].to_numpy(), pa.int64()),
            "episode_index": pa.array(np.full(n, ep, dtype=np.int64)),
            "index": pa.array(np.zeros(n, dtype=np.int64)),
            "task_index": pa.array(np.full(n, tasks.get(task_of.get(ep) or "", 0), dtype=np.int64)),
        })
        yield ep, pa.table(columns)


def _export_rate(cat: Catalog, episodes: list[int]) -> float:
    """The one rate of the exported episodes: LeRobot declares a single fps for a dataset."""
    rates = run_sql(cat.con, "SELECT DISTINCT episode_index, fps FROM episodes WHERE list_contains($e, episode_index)",
                    {"e": [int(e) for e in episodes]})["fps"].to_pylist()
    rates = [r for r in rates if r] or [cat.info["fps"]]
    low, high = min(rates), max(rates)
    if high > canonical.RATES_AGREE * low:
        raise BadInput(cat.info["source"], f"the episodes to export run at {low:.3g} to {high:.3g} Hz and a LeRobot "
                                           "dataset has one fps: export episodes of one rate (the episodes view "
                                           "has each one's fps), or land with --fps to declare one")
    return float(sorted(rates)[len(rates) // 2])


def _steps_info(cat: Catalog, tasks: dict[str, int], episodes: list[int]) -> dict:
    """meta/info.json for a dataset made from the steps view."""
    info = cat.info
    features = {"action": {"dtype": "float32", "shape": [info["action_dim"]], "names": None}}
    if info.get("state_dim"):
        features["observation.state"] = {"dtype": "float32", "shape": [info["state_dim"]], "names": None}
    for name, dtype in (("timestamp", "float32"), ("frame_index", "int64"), ("episode_index", "int64"),
                        ("index", "int64"), ("task_index", "int64")):
        features[name] = {"dtype": dtype, "shape": [1], "names": None}
    return {"codebase_version": "v3.0", "robot_type": info.get("robot"), "fps": _export_rate(cat, episodes),
            "chunks_size": CHUNKS_SIZE, "features": features,
            "calibra_source": {"source": info["source"], "format": info["format"]}}


# The columns LeRobot's loader needs on every frame, and their dtypes where a source lacks them.
BOOKKEEPING = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64", "index": "int64",
               "task_index": "int64"}


def _reindex(table: pa.Table, new: int, start: int, task: int, fps: float) -> pa.Table:
    """The episode renumbered ``new`` from global index ``start``; a bookkeeping column the source
    lacks (some recorders write no index or task_index) is added: LeRobot's loader reads them."""
    n = table.num_rows
    for name, values in (("episode_index", np.full(n, new, dtype=np.int64)),
                         ("index", np.arange(start, start + n, dtype=np.int64))):
        if name in table.column_names:
            i = table.column_names.index(name)
            table = table.set_column(i, name, pa.array(values, table.schema.field(name).type))
        else:
            table = table.append_column(name, pa.array(values))
    # Built only where missing (the frames before timestamp, which is placed from them).
    missing = {"frame_index": lambda: np.arange(n, dtype=np.int64),
               "timestamp": lambda: (table["frame_index"].to_numpy() / fps).astype(np.float32),
               "task_index": lambda: np.full(n, task, dtype=np.int64)}
    for name, values in missing.items():
        if name not in table.column_names:
            table = table.append_column(name, pa.array(values()))
    return table


def _tasks(root: Path, version: str) -> list[tuple[int, str]]:
    if version == "v3.0" and (root / layout.TASKS_PARQUET).exists():
        t = pq.read_table(root / layout.TASKS_PARQUET)
        text = "task" if "task" in t.column_names else next(c for c in t.column_names if c != "task_index")
        return sorted(zip(t["task_index"].to_pylist(), t[text].to_pylist(), strict=True))
    out = []
    if (root / layout.TASKS_JSONL).exists():
        for line in (root / layout.TASKS_JSONL).read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                out.append((int(row["task_index"]), str(row["task"])))
    return sorted(out)


def check_destination(out, version: str | None, flag: str = "--export folder") -> Path:
    """An export's folder and version, checked before any work: a new or empty folder, a known
    version. ``flag`` is the option that named the folder, for the message."""
    if version is not None and version not in VERSIONS:
        raise BadInput(version, f"is not an export version ({', '.join(VERSIONS)})")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise BadInput(out, f"exists and is not empty (or not a folder): choose another {flag}")
    return out


def export_lerobot(cat: Catalog, episodes: list[int], out, version: str | None = None, transform=None,
                   features: dict | None = None, video_offsets: dict[int, float] | None = None) -> dict:
    """Write ``episodes`` of a LeRobot dataset as a new LeRobot dataset in ``out``; return a summary.

    A transform (calibra retarget, cure) passes ``transform(episode, table) -> table``, applied to
    each episode's frames before they are written, and ``features``: info.json features it replaces
    (a feature set to None is dropped, videos included). ``video_offsets``: seconds a transform cut
    from the start of an episode (cure's trim), so a v3.0 export's video range starts that much later."""
    info_json = cat.info
    root = Path(info_json["root"])
    lerobot = info_json["format"] == "lerobot"
    task_names = sorted({r["task"] for r in fetch_rows(cat.con, "SELECT DISTINCT task FROM episodes")
                         if r["task"]})
    step_tasks = {t: i for i, t in enumerate(task_names)}
    # Another format is written from the steps view: action, state, timestamps, task.
    source_info = (json.loads((root / layout.INFO_PATH).read_text()) if lerobot
                   else _steps_info(cat, step_tasks, episodes))
    source_version = ("v3.0" if info_json["format_version"] == "v3.0" else "v2.1") if lerobot else "v3.0"
    version = version or source_version
    out = Path(out)
    check_destination(out, version)
    if features:
        merged = {**(source_info.get("features") or {}), **features}
        source_info = {**source_info, "features": {k: v for k, v in merged.items() if v is not None}}
    video_keys = [k for k, f in (source_info.get("features") or {}).items() if f.get("dtype") == "video"]
    ranges = video_ranges(root) if lerobot and source_version == "v3.0" else {}
    has_videos = bool(video_keys) and (root / "videos").is_dir() and any((root / "videos").rglob("*.mp4"))
    if source_version == "v3.0" and version == "v2.1" and has_videos:
        raise BadInput(root, "holds v3.0 videos (shared files, episodes as time ranges): a v2.1 export would "
                             "need them re-encoded; export as v3.0")
    kept = sorted(int(e) for e in episodes)
    rows = fetch_rows(cat.con, "SELECT episode_index, task, source_file FROM episodes")
    task_of = {r["episode_index"]: r["task"] for r in rows}
    tmp = ws.temp_path_beside(out)
    tmp.mkdir(parents=True)
    frames = _source_frames(root, rows, kept) if lerobot else _steps_frames(cat, kept, step_tasks)
    if transform is not None:
        frames = ((ep, transform(ep, table)) for ep, table in frames)
    tasks = _tasks(root, source_version) if lerobot else [(i, t) for t, i in step_tasks.items()]
    try:
        summary = _write(root, tmp, source_info, version, source_version, frames, task_of, video_keys, ranges, tasks,
                         video_offsets or {})
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {**summary, "path": str(out)}


def _write(root, tmp, source_info, version, source_version, frames, task_of, video_keys, ranges, tasks,
           video_offsets) -> dict:
    (tmp / "meta").mkdir(parents=True)
    task_index = {text: i for i, text in tasks}
    chunks = source_info.get("chunks_size") or CHUNKS_SIZE
    episode_rows, stats, all_tables, videos_linked, start = [], [], [], 0, 0
    numeric = None
    for new, (old, table) in enumerate(frames):
        table = _reindex(table, new, start, task_index.get(task_of.get(old), 0), float(source_info["fps"]))
        numeric = numeric or _numeric_features(source_info, table)
        ep_stats = {name: _stats(_values(table[name]), version == "v3.0") for name in numeric}
        stats.append(ep_stats)
        length = table.num_rows
        row = {"episode_index": new, "tasks": [task_of.get(old) or NO_TASK], "length": length,
               "source_episode_index": old}
        if version == "v2.1":
            path = tmp / layout.V21_DATA_PATH.format(episode_chunk=new // chunks, episode_index=new)
            path.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(table, path)
            for key in video_keys:
                src = root / V21_VIDEO.format(chunk=old // chunks, key=key, episode=old)
                if src.exists():
                    _link(src, tmp / V21_VIDEO.format(chunk=new // chunks, key=key, episode=new))
                    videos_linked += 1
        else:
            all_tables.append(table)
            row.update({"data/chunk_index": 0, "data/file_index": 0, "dataset_from_index": start,
                        "dataset_to_index": start + length})
            for key in video_keys:
                src_range = ranges.get(old)
                offset = video_offsets.get(old)
                if source_version == "v3.0" and src_range:
                    for part in ("chunk_index", "file_index", "from_timestamp", "to_timestamp"):
                        row[f"videos/{key}/{part}"] = src_range.get(f"videos/{key}/{part}")
                    if offset is not None:
                        start_s = (src_range.get(f"videos/{key}/from_timestamp") or 0.0) + offset
                        row[f"videos/{key}/from_timestamp"] = start_s
                        row[f"videos/{key}/to_timestamp"] = start_s + length / float(source_info["fps"])
                    c, f = src_range.get(f"videos/{key}/chunk_index"), src_range.get(f"videos/{key}/file_index")
                    src = root / V30_VIDEO.format(key=key, chunk=c or 0, file=f or 0)
                    dst = tmp / V30_VIDEO.format(key=key, chunk=c or 0, file=f or 0)
                else:  # a v2.1 episode's own video becomes a v3.0 file holding just it
                    src = root / V21_VIDEO.format(chunk=old // chunks, key=key, episode=old)
                    dst = tmp / V30_VIDEO.format(key=key, chunk=new // chunks, file=new % chunks)
                    row.update({f"videos/{key}/chunk_index": new // chunks, f"videos/{key}/file_index": new % chunks,
                                f"videos/{key}/from_timestamp": offset or 0.0,
                                f"videos/{key}/to_timestamp": (offset or 0.0) + length / float(source_info["fps"])})
                if src.exists() and not dst.exists():
                    _link(src, dst)
                    videos_linked += 1
            for name, s in ep_stats.items():
                for stat, value in s.items():
                    row[f"stats/{name}/{stat}"] = value
        episode_rows.append(row)
        start += length
    if not episode_rows:
        raise BadInput(str(root), "no episode to export: the coreset is empty")
    # LeRobot's loader needs a task for every frame: a source that records none gets one, said so.
    tasks = tasks or [(0, t) for t in sorted({t for t in task_of.values() if t})[:1]] or [(0, NO_TASK)]
    info = dict(source_info)
    declared = dict(info.get("features") or {})
    for name, dtype in BOOKKEEPING.items():
        declared.setdefault(name, {"dtype": dtype, "shape": [1], "names": None})
    info["features"] = declared
    info.update({"codebase_version": version, "total_episodes": len(episode_rows), "total_frames": start,
                 "total_tasks": len(tasks), "chunks_size": chunks, "splits": {"train": f"0:{len(episode_rows)}"}})
    if version == "v2.1":
        info.update({"data_path": layout.V21_DATA_PATH, "total_chunks": (len(episode_rows) - 1) // chunks + 1,
                     "total_videos": videos_linked})
        if video_keys:
            info["video_path"] = layout.V21_VIDEO_PATH
        _jsonl(tmp / layout.EPISODES_JSONL, [{k: r[k] for k in ("episode_index", "tasks", "length")}
                                             for r in episode_rows])
        _jsonl(tmp / layout.TASKS_JSONL, [{"task_index": i, "task": t} for i, t in tasks])
        _jsonl(tmp / layout.EPISODES_STATS_JSONL, [{"episode_index": r["episode_index"], "stats": s}
                                                   for r, s in zip(episode_rows, stats, strict=True)])
        for key in ("files_size_in_mb", "data_files_size_in_mb", "video_files_size_in_mb"):
            info.pop(key, None)
    else:
        path = tmp / V30_DATA.format(chunk=0, file=0)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.concat_tables(all_tables, promote_options="default"), path)
        info.update({"data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"})
        if video_keys:
            info["video_path"] = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
        info.pop("total_chunks", None)
        info.pop("total_videos", None)
        meta = tmp / V30_EPISODES
        meta.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_pylist([{k: v for k, v in r.items() if k != "source_episode_index"}
                                             for r in episode_rows]), meta)
        pq.write_table(_tasks_table(tasks), tmp / layout.TASKS_PARQUET)
    merged = {name: _merge([s[name] for s in stats]) for name in stats[0]}
    (tmp / layout.STATS_JSON).write_text(json.dumps(merged, indent=2))
    (tmp / layout.INFO_PATH).write_text(json.dumps(info, indent=4))
    return {"codebase_version": version, "n_episodes": len(episode_rows), "n_frames": start,
            "videos_linked": videos_linked,
            "episode_map": {r["source_episode_index"]: r["episode_index"] for r in episode_rows}}


def _tasks_table(tasks: list[tuple[int, str]]) -> pa.Table:
    """meta/tasks.parquet as LeRobot writes it: pandas' index holds the task text."""
    pandas = {"index_columns": ["__index_level_0__"],
              "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object",
                                  "metadata": {"encoding": "UTF-8"}}],
              "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                           "numpy_type": "int64", "metadata": None},
                          {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                           "numpy_type": "object", "metadata": None}],
              "attributes": {}, "creator": {"library": "calibra"}, "pandas_version": "2.2.0"}
    table = pa.table({"task_index": pa.array([i for i, _ in tasks], pa.int64()),
                      "__index_level_0__": pa.array([t for _, t in tasks], pa.string())})
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas).encode()})


def _jsonl(path: Path, rows: list[dict]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
