"""LeRobot datasets, codebase v2.0 / v2.1 (one Parquet per episode) and v3.0 (chunked files).

Nothing is copied: the steps view reads the source Parquet directly with the feature columns
renamed. Landing reads the footers, and the episode_index / frame_index / timestamp / index
columns only of the files whose footer's statistics do not already bound them for one episode
(v2.x files as pyarrow writes them need no read; v3.0's files hold many episodes), and compares
what it finds with what meta/ declares.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path

import duckdb

from calibra import sqlfiles
from calibra.adapters import lerobot_layout as layout
from calibra.adapters import lerobot_videos
from calibra.adapters.base import (
    CRITICAL,
    FILES_PER_QUERY,
    INFO,
    WARNING,
    Feature,
    Finding,
    Landing,
    file_key,
    tree_fingerprint,
)
from calibra.errors import BadInput
from calibra.lazy import pa, pq

NAME = "lerobot"
OPTIONS: tuple[str, ...] = ()  # format-specific landing options (none: the columns say everything)


def detect(path: Path) -> bool:
    return path.is_dir() and (path / layout.INFO_PATH).is_file()


def fingerprint(path: Path) -> str:
    return tree_fingerprint(path, ("meta", layout.DATA_DIR))


def _read_info(root: Path) -> dict:
    info_path = root / layout.INFO_PATH
    try:
        info = json.loads(info_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise BadInput(info_path, f"cannot be read as JSON ({exc})") from None
    if not isinstance(info, dict):
        raise BadInput(info_path, "is not a JSON object")
    return info


def _flat_names(names) -> list[str] | None:
    # v2.1 exports sometimes nest the list ([[...]]), and some write {"motors": [...]}.
    if isinstance(names, dict):
        names = next(iter(names.values()), None)
    if isinstance(names, list) and len(names) == 1 and isinstance(names[0], list):
        names = names[0]
    if isinstance(names, list) and all(isinstance(n, str) for n in names):
        return names
    return None


def _features(info: dict) -> list[Feature]:
    out = []
    for name, spec in (info.get("features") or {}).items():
        if not isinstance(spec, dict):
            continue
        dtype = str(spec.get("dtype", "unknown"))
        shape = [int(s) for s in spec.get("shape") or [] if isinstance(s, int | float)]
        if dtype in layout.IMAGE_DTYPES:
            kind = dtype
        elif name in layout.INDEX_COLUMNS:
            kind = "index"
        elif dtype.startswith(("float", "int", "uint", "bool")):
            kind = "numeric"
        else:
            kind = "other"
        out.append(Feature(name, dtype, shape, kind, _flat_names(spec.get("names"))))
    return out


def _pick_key(requested, candidates, available, role, path) -> tuple[str | None, str | None]:
    if requested:
        if requested not in available:
            raise BadInput(path, f"has no column '{requested}' for --{role}-key (columns: {sorted(available)})")
        return requested, None
    for key in candidates:
        if key in available:
            default = candidates[0]
            note = None if key == default else f"{role}: using '{key}' (no '{default}' column)"
            return key, note
    return None, None


def _is_image_column(field: pa.Field) -> bool:
    t = field.type
    if pa.types.is_binary(t) or pa.types.is_large_binary(t):
        return True
    return pa.types.is_struct(t) and any(t.field(i).name == "bytes" for i in range(t.num_fields))


# The columns whose footer statistics can stand for reading them (lerobot_episode_frames.sql).
COUNTED = ("episode_index", "timestamp", "frame_index", "index", "next.success")


def read_schemas(files: list[Path]) -> list[tuple[pa.Schema | None, str | None, dict | None]]:
    """Each file's schema, or the error reading it, and what its footer's statistics say of the
    COUNTED columns (``footer_counts``); a map step: the engine may run it on shards."""

    distinct: list[pa.Schema] = []

    def read(p: Path):
        try:
            metadata = pq.read_metadata(p)
            # Without the key-value metadata (LeRobot's copy of info.json in every file): nothing
            # here reads it, and 20,000 copies of it held 250 MB.
            schema = metadata.schema.to_arrow_schema().remove_metadata()
        except Exception as exc:  # pyarrow raises several kinds for a damaged file
            return None, str(exc), None
        counts = footer_counts(metadata)
        # One object per distinct schema: a dataset's files nearly always share one, and 20,000
        # copies of it took the footers from 95 to 182 MB (measured at 20,000 files).
        for known in distinct[-8:]:  # the last few: files of a schema come together
            if known.equals(schema):
                return known, None, counts
        distinct.append(schema)
        return schema, None, counts

    return [read(p) for p in files]  # one after another: threads were slower (measured 5x)


def footer_counts(metadata) -> dict | None:
    """The rows and each COUNTED column's (min, max) over the file, from the row groups'
    statistics, where the file holds one episode and the statistics cover every value present;
    None where they do not say (the frames are then read, lerobot_episode_frames.sql)."""
    names = {metadata.schema.column(i).path: i for i in range(metadata.num_columns)}
    out: dict = {"rows": metadata.num_rows}
    for name in COUNTED:
        if name not in names:
            continue
        low = high = None
        for g in range(metadata.num_row_groups):
            stats = metadata.row_group(g).column(names[name]).statistics
            if stats is None:
                return None
            if stats.num_values == 0:  # only NULLs here: nothing to bound
                continue
            if not stats.has_min_max:
                return None
            low = stats.min if low is None else min(low, stats.min)
            high = stats.max if high is None else max(high, stats.max)
        out[name] = (low, high)
    episode = out.get("episode_index")
    if metadata.num_rows == 0 or episode is None or episode[0] is None or episode[0] != episode[1]:
        return None  # several episodes, or none: read the rows
    if _nulls(metadata, names["episode_index"]):
        return None  # frames without an episode: the query groups them apart
    return out


def _nulls(metadata, column: int) -> bool:
    return any(metadata.row_group(g).column(column).statistics.null_count
               for g in range(metadata.num_row_groups))


def _mapped(mapper, function, items: list) -> list:
    """``function`` over ``items``: here at once, or over the mapper's shards with the results joined in order."""
    if mapper is None:
        return function(items)
    return [r for part in mapper.map(function, mapper.file_shards(items)) for r in part]


def _read_footers(root: Path, mapper=None) -> tuple[dict[Path, pa.Schema], dict[Path, str], dict[Path, dict]]:
    """Every file under data/: the schema of each readable Parquet file, the error of the rest,
    and what the footers' statistics say of the files that hold one episode each."""
    files = sorted(p for p in (root / layout.DATA_DIR).rglob("*") if p.is_file() and not p.name.startswith("."))
    results = _mapped(mapper, read_schemas, files)
    schemas = {p: s for p, (s, _, _) in zip(files, results, strict=True) if s is not None}
    errors = {p: e for p, (_, e, _) in zip(files, results, strict=True) if e is not None}
    counts = {p: c for p, (_, _, c) in zip(files, results, strict=True) if c is not None}
    return schemas, errors, counts


def _classify_files(root: Path, schemas: dict, errors: dict, action_key: str, findings: list[Finding]):
    """Keep the files that hold this dataset's frames; report the others.

    Files that are not this dataset's frames are reported once per folder, not once per file:
    a recorder's side folder of 171 JSON files is one finding, not 171.
    """
    strays: dict[tuple[str, str], list[str]] = {}
    for p, error in errors.items():
        rel = str(p.relative_to(root))
        if p.suffix == ".parquet":
            findings.append(Finding("unreadable_file", CRITICAL,
                                    f"{rel} cannot be read as Parquet ({error}); its episodes are missing",
                                    scope="file", file=rel))
        else:
            strays.setdefault((str(Path(rel).parent), "not Parquet"), []).append(p.name)
    good = {}
    for p, schema in schemas.items():
        rel = str(p.relative_to(root))
        if "episode_index" not in schema.names or action_key not in schema.names:
            strays.setdefault((str(Path(rel).parent), "with another schema"), []).append(p.name)
            continue
        if p.suffix != ".parquet":
            findings.append(Finding("file_name", WARNING, f"{rel} holds frames but has no .parquet extension",
                                    scope="file", file=rel))
        good[p] = schema
    for (folder, why), names in sorted(strays.items()):
        names.sort()
        shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        severity = INFO if why == "not Parquet" else WARNING
        findings.append(Finding("stray_file", severity,
                                f"{folder}/: {len(names)} file(s) {why}, ignored ({shown})",
                                scope="file", file=f"{folder}/{names[0]}"))
    return sorted(good), good


def _declared_episodes(root: Path, version: str, findings: list[Finding]) -> dict[int, dict]:
    """episode_index -> {'length', 'task'} as meta/ declares them."""
    declared: dict[int, dict] = {}
    if version == "v3.0":
        files = sorted((root / layout.EPISODES_DIR).rglob("*.parquet"))
        for p in files:
            try:
                t = pq.read_table(p, columns=None)
            except Exception as exc:
                findings.append(Finding("unreadable_file", CRITICAL, f"{p.relative_to(root)}: {exc}",
                                        scope="file", file=str(p.relative_to(root))))
                continue
            cols = set(t.column_names)
            for row in t.select([c for c in ("episode_index", "length", "tasks") if c in cols]).to_pylist():
                tasks = row.get("tasks") or []
                declared[int(row["episode_index"])] = {
                    "length": row.get("length"),
                    "task": tasks[0] if tasks else None,
                }
        return declared
    path = root / layout.EPISODES_JSONL
    if not path.exists():
        return declared
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            tasks = row.get("tasks") or []
            declared[int(row["episode_index"])] = {"length": row.get("length"), "task": tasks[0] if tasks else None}
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            findings.append(Finding("metadata", WARNING,
                                    f"{layout.EPISODES_JSONL} line {lineno} is not a valid episode record"))
    return declared


def _tasks(root: Path, version: str) -> dict[int, str]:
    if version == "v3.0":
        path = root / layout.TASKS_PARQUET
        if not path.exists():
            return {}
        t = pq.read_table(path)
        text_col = "task" if "task" in t.column_names else next(
            (c for c in t.column_names if c != "task_index"), None)
        if text_col is None or "task_index" not in t.column_names:
            return {}
        return {int(i): str(s) for i, s in zip(t["task_index"].to_pylist(), t[text_col].to_pylist(), strict=True)}
    path = root / layout.TASKS_JSONL
    out = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
                out[int(row["task_index"])] = str(row["task"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                continue
    return out


def _fixed_width(schemas, key: str) -> int | None:
    """The vector width when every file stores ``key`` as one fixed_size_list, else None."""
    widths = set()
    for schema in schemas:
        t = schema.field(key).type if key in schema.names else None
        if t is None or not pa.types.is_fixed_size_list(t):
            return None
        widths.add(t.list_size)
    return widths.pop() if len(widths) == 1 else None


def frames_query(sql: str, files: list[Path]) -> list[tuple]:
    """The episode-frames query over some files (a map step: the engine may run it on shards)."""
    con = duckdb.connect()
    con.execute("SET enable_progress_bar = false")  # a long landing query must not draw on stdout
    return con.execute(sql, {"files": [str(f) for f in files]}).fetchall()


def _footer_row(path: Path, counts: dict, fps: float, has_ts: bool, has_index: bool, has_success: bool,
                widths: tuple) -> tuple | None:
    """lerobot_episode_frames.sql's row for a one-episode file, from its footer's statistics; None
    where they lack a column the row needs."""
    needed = ["timestamp" if has_ts else "frame_index"] + ["index"] * has_index + ["next.success"] * has_success
    if any(counts.get(c, (None, None))[0] is None for c in needed):
        return None
    t0, t1 = counts["timestamp"] if has_ts else (v / fps for v in counts["frame_index"])
    index = counts["index"] if has_index else (None, None)
    return (int(counts["episode_index"][0]), str(path), counts["rows"], float(t0), float(t1), *widths,
            *index, bool(counts["next.success"][1]) if has_success else None)


def _episode_frames(files: list[Path], schemas, fps: float, has_ts: bool, action_key: str,
                    state_key: str | None, union_by_name: bool, mapper=None, counts: dict | None = None):
    """One row per (episode, file): frame counts, time span and vector widths. A file of one
    episode whose footer's statistics give its rows, times and index (as pyarrow and LeRobot
    write them) is not read: that query opened every file again, 0.4 s of a 6 s audit of 2,000
    files. The others are read."""

    def width(agg: str, key: str | None) -> str:
        if key is None:
            return "NULL"
        fixed = _fixed_width(schemas, key)
        # A fixed_size_list's width is in the schema: reading the vectors to measure it is waste.
        return str(fixed) if fixed is not None else f"{agg}(len({sqlfiles.ident(key)}))"

    schemas = list(schemas)
    has_index = all("index" in s.names for s in schemas)
    has_success = all("next.success" in s.names and pa.types.is_boolean(s.field("next.success").type)
                      for s in schemas)
    fixed = [None if key is None else _fixed_width(schemas, key) for key in (action_key, state_key)]
    known = {}
    if all(w is not None or key is None for w, key in zip(fixed, (action_key, state_key), strict=True)):
        widths = tuple(w for w in fixed for _ in range(2))  # (action min, max, state min, max)
        for path in files:
            row = _footer_row(path, (counts or {}).get(path) or {}, fps, has_ts, has_index, has_success, widths)
            if row is not None:
                known[path] = row
    unread = [p for p in files if p not in known]
    sql = sqlfiles.render(
        "adapters/lerobot_episode_frames",
        timestamp="timestamp" if has_ts else f"frame_index / {float(fps)}",
        width=width, action=action_key, state=state_key, has_index=has_index, has_success=has_success,
        union_by_name="true" if union_by_name else "false",
    )
    # One row per (episode, file): rows of shards of files (the mapper's, else groups of
    # FILES_PER_QUERY) are the rows of all files, re-sorted (the query orders one shard's rows).
    query = functools.partial(frames_query, sql)
    if not unread:
        rows = []
    elif mapper is not None:
        rows = _mapped(mapper, query, unread)
    else:
        rows = [r for i in range(0, len(unread), FILES_PER_QUERY) for r in query(unread[i: i + FILES_PER_QUERY])]
    if known:
        rows += known.values()
    return sorted(rows, key=lambda r: (r[0], r[1])) if mapper or known or len(unread) > FILES_PER_QUERY else rows


def land(root: Path, source: str, steps_dir: Path | None = None, action_key: str | None = None,
         state_key: str | None = None, on_step=None, mapper=None) -> Landing:
    """Describe a local LeRobot folder as a Landing (nothing is written to ``steps_dir``). A
    ``mapper`` (the Ray engine's) runs the per-file work, footers and frame counts, on shards of files."""
    root = Path(root)
    info = _read_info(root)
    findings: list[Finding] = []
    version = str(info.get("codebase_version", "v2.1"))
    if version not in layout.CODEBASE_VERSIONS:
        findings.append(Finding("metadata", WARNING,
                                f"codebase_version '{version}' is not one Calibra knows; read as v2.1"))
        version = "v3.0" if (root / layout.EPISODES_DIR).is_dir() else "v2.1"
    try:
        fps = float(info.get("fps") or 0)
    except (TypeError, ValueError):
        fps = 0.0
    if fps <= 0:
        raise BadInput(root / layout.INFO_PATH, "declares no positive fps")
    features = _features(info)

    declared_keys = {f.name for f in features}
    all_schemas, errors, counts = _read_footers(root, mapper)
    framed = [s for s in all_schemas.values() if "episode_index" in s.names]
    if not framed:
        raise BadInput(root / layout.DATA_DIR, "holds no readable Parquet file with an episode_index column")
    available = set().union(*(set(s.names) for s in framed))
    action, action_note = _pick_key(action_key, layout.ACTION_KEYS, available, "action", root)
    if action is None:
        raise BadInput(root, f"has no action column (looked for {', '.join(layout.ACTION_KEYS)}); "
                             f"name one with --action-key (columns: {', '.join(sorted(available))})")
    state, state_note = _pick_key(state_key, layout.STATE_KEYS, available, "state", root)
    files, schemas = _classify_files(root, all_schemas, errors, action, findings)
    if not files:
        raise BadInput(root / layout.DATA_DIR, f"no data file has the '{action}' column")
    notes = [n for n in (action_note, state_note) if n]
    if state is None:
        notes.append("state: none found; state metrics will be empty (name one with --state-key)")

    image_columns = sorted({f.name for f in features if f.kind in layout.IMAGE_DTYPES} | {
        fld.name for s in schemas.values() for fld in s if _is_image_column(fld)})
    for f in features:
        if f.name == action:
            f.kind = "action"
        elif f.name == state:
            f.kind = "state"
    for col in sorted(available - declared_keys - set(layout.INDEX_COLUMNS)):
        if col not in image_columns:
            findings.append(Finding("metadata", INFO, f"column '{col}' is in the data but not in info.json features"))
    extras = sorted(
        c for c in available
        if c not in image_columns and c not in layout.INDEX_COLUMNS and c not in (action, state)
        and all(_numeric(s.field(c).type) for s in schemas.values() if c in s.names)
    )
    has_ts = all("timestamp" in s.names for s in schemas.values())
    # Binding union_by_name reads every footer again on every query: only pay it when files differ.
    distinct = {id(s): s for s in schemas.values()}.values()  # read_schemas shares equal schemas
    union_by_name = len({s.to_string(show_schema_metadata=False) for s in distinct}) > 1

    try:
        rows = _episode_frames(files, schemas.values(), fps, has_ts, action, state, union_by_name, mapper, counts)
    except duckdb.Error as exc:
        raise BadInput(root / layout.DATA_DIR, f"data files cannot be read together ({exc})") from None

    declared = _declared_episodes(root, version, findings)
    tasks = _tasks(root, version)
    by_episode: dict[int, dict] = {}
    for ep, fname, n, t0, t1, amin, amax, smin, smax, _, _, success in rows:
        rel = os.path.relpath(fname, root)  # never resolve: Hub snapshots are symlinks into blobs/
        e = by_episode.setdefault(ep, {"n": 0, "t0": t0, "t1": t1, "files": [], "keys": [], "success": None})
        if success is not None:
            e["success"] = bool(e["success"]) or bool(success)
        e["n"] += n
        e["t0"], e["t1"] = min(e["t0"], t0), max(e["t1"], t1)
        e["files"].append(rel)
        e["keys"].append(file_key(Path(fname)))
        if amin != amax:
            findings.append(Finding("ragged_vector", WARNING, f"action width varies from {amin} to {amax}",
                                    scope="episode", episode_index=ep, file=rel))
        if state and smin != smax:
            findings.append(Finding("ragged_vector", WARNING, f"state width varies from {smin} to {smax}",
                                    scope="episode", episode_index=ep, file=rel))
    action_dim = max((r[5] or 0) for r in rows) if rows else None
    state_dim = max((r[7] or 0) for r in rows) if rows and state else None
    if state and action_dim != state_dim:
        notes.append(f"action has {action_dim} dimensions and state {state_dim}")

    _compare_with_meta(info, declared, by_episode, findings)
    _check_global_index(rows, findings)
    findings += lerobot_videos.frame_findings(root, info, version, {e: v["n"] for e, v in by_episode.items()}, fps)

    episode_ids = sorted(by_episode)
    table = pa.table({
        "episode_index": pa.array(episode_ids, pa.int64()),
        "n_frames": pa.array([by_episode[e]["n"] for e in episode_ids], pa.int64()),
        "duration_s": pa.array([by_episode[e]["t1"] - by_episode[e]["t0"] for e in episode_ids], pa.float64()),
        "fps": pa.array([fps] * len(episode_ids), pa.float64()),
        "task": pa.array([(declared.get(e) or {}).get("task") or tasks.get(0) for e in episode_ids], pa.string()),
        "declared_length": pa.array([(declared.get(e) or {}).get("length") for e in episode_ids], pa.int64()),
        "source_file": pa.array([";".join(by_episode[e]["files"]) for e in episode_ids], pa.string()),
        "source_key": pa.array([":".join(by_episode[e]["keys"]) for e in episode_ids], pa.string()),
    })
    if any(by_episode[e]["success"] is not None for e in episode_ids):
        table = table.append_column("success", pa.array([by_episode[e]["success"] for e in episode_ids], pa.bool_()))
    ts_expr = '"timestamp"' if has_ts else f"frame_index / {fps}"
    # Per-camera capture times, where a recorder wrote them as scalar columns beside the frame's.
    cameras = sorted(c for c in extras if "timestamp" in c.lower()
                     and all(not pa.types.is_nested(s.field(c).type) for s in schemas.values() if c in s.names))
    columns = {
        "episode_index": '"episode_index"',
        "frame_index": '"frame_index"',
        "timestamp": ts_expr,
        "action": f'"{action}"',
        "state": f'"{state}"' if state else "NULL",
        "camera_timestamps": ("list_value(" + ", ".join(sqlfiles.ident(c) for c in cameras) + ")")
        if cameras else "NULL",
    }
    return Landing(
        source=source, root=root, format=NAME, format_version=version, fps=fps,
        robot=info.get("robot_type"), features=features, action_key=action, state_key=state,
        key_notes=notes, data_files=files, columns=columns, extra_columns=extras, union_by_name=union_by_name,
        image_columns=image_columns, episodes=table, findings=findings,
        declared={**{k: info.get(k) for k in ("total_episodes", "total_frames", "total_tasks")},
                  "stats": _declared_stats(root, {"action": action, "state": state})},
        action_dim=action_dim, state_dim=state_dim,
    )


def _declared_stats(root: Path, keys: dict[str, str | None]) -> dict:
    """meta/stats.json's per-dimension min, max, mean and std of action and state, as declared."""
    path = root / layout.STATS_JSON
    try:
        stats = json.loads(path.read_text()) if path.exists() else {}
    except (OSError, json.JSONDecodeError):
        return {}
    out = {}
    for role, key in keys.items():
        entry = stats.get(key) if key else None
        fields = ("min", "max", "mean", "std")
        if isinstance(entry, dict) and all(isinstance(entry.get(f), list) for f in fields):
            try:
                values = {f: [float(v) for v in entry[f]] for f in fields}
            except (TypeError, ValueError):
                continue
            if len({len(v) for v in values.values()}) == 1:
                out[role] = values
    return out


def _numeric(t: pa.DataType) -> bool:
    if pa.types.is_list(t) or pa.types.is_large_list(t) or pa.types.is_fixed_size_list(t):
        t = t.value_type
    return pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_boolean(t)


def _check_global_index(rows, findings: list[Finding]) -> None:
    """LeRobot's global ``index`` runs without gaps or overlaps across episodes, in episode order."""
    spans = sorted((r[9], r[10]) for r in rows if r[9] is not None)
    gaps = overlaps = 0
    for (_, hi0), (lo1, _) in zip(spans, spans[1:], strict=False):
        gaps += lo1 > hi0 + 1
        overlaps += lo1 <= hi0
    if gaps or overlaps:
        findings.append(Finding("index_continuity", WARNING,
                                f"the global index column has {gaps} gap(s) and {overlaps} overlap(s) between "
                                "episodes (frames lost, or episodes written twice)"))


def _compare_with_meta(info: dict, declared: dict, found: dict, findings: list[Finding]) -> None:
    total_episodes, total_frames = info.get("total_episodes"), info.get("total_frames")
    n_frames = sum(e["n"] for e in found.values())
    if isinstance(total_episodes, int) and total_episodes != len(found):
        findings.append(Finding("metadata", WARNING,
                                f"info.json declares {total_episodes} episodes; the data holds {len(found)}"))
    if isinstance(total_frames, int) and total_frames != n_frames:
        findings.append(Finding("metadata", WARNING,
                                f"info.json declares {total_frames} frames; the data holds {n_frames}"))
    missing = sorted(set(declared) - set(found))
    if missing:
        shown = ", ".join(map(str, missing[:10])) + (" …" if len(missing) > 10 else "")
        findings.append(Finding("missing_episodes", WARNING,
                                f"{len(missing)} episodes declared in meta/ have no data: {shown}"))
    undeclared = sorted(set(found) - set(declared)) if declared else []
    if undeclared:
        findings.append(Finding("metadata", WARNING,
                                f"{len(undeclared)} episodes in the data are not declared in meta/"))
    for ep, e in found.items():
        length = (declared.get(ep) or {}).get("length")
        if isinstance(length, int) and length != e["n"]:
            findings.append(Finding("episode_length", WARNING,
                                    f"meta/ declares {length} frames; the data holds {e['n']}",
                                    scope="episode", episode_index=ep))
