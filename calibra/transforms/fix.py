"""calibra fix: a LeRobot dataset whose meta/ says what its data holds.

The repair is an export of every episode that stays (calibra.coreset.export): info.json totals
and splits, per-episode lengths and index ranges, the global index, stats and tasks are all
rewritten from the frames. On top of that, fix drops the episodes asked for (by index, or those
carrying a flag of a given severity) and the video features whose files are not there, then
audits the output and counts, check by check, the findings before and after.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

from calibra.adapters import lerobot_layout as layout
from calibra.dataset import Dataset
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import pa, pq
from calibra.transforms import output
from calibra.transforms.videos import missing_videos, mostly_missing

MANIFEST = "fix_manifest.json"
# The findings a fix is meant to remove, and what it does about each.
REPAIRS = {
    "metadata": "info.json totals, splits, features and episode records rewritten from the data",
    "missing_episodes": "episodes declared without data are no longer declared",
    "episode_length": "each episode's declared length is its frame count",
    "index_continuity": "the global index runs 0..N-1 across episodes without gaps or overlaps",
    "stats_json": "meta/stats.json and the per-episode stats recomputed from the data",
    "missing_videos": "video features most episodes lack dropped, the episodes lacking the others dropped",
    "file_name": "frames written to files LeRobot's layout names",
    "stray_file": "files that are not this dataset's frames left out",
    "unreadable_file": "unreadable files left out (their episodes were already missing)",
}
SEVERITIES = {"critical": ("critical",), "warning": ("critical", "warning")}


def undeclared_features(ds: Dataset, info: dict) -> dict[str, dict]:
    """Columns the data holds that info.json does not declare, as the features that declare them."""
    names = [c for c in ds.info["steps"]["extra_columns"] if c not in (info.get("features") or {})]
    if not names:
        return {}
    schema = pq.read_schema(ds.info["steps"]["files"][0])
    out = {}
    for name in names:
        t = schema.field(name).type if name in schema.names else None
        if t is None:
            continue
        width = [t.list_size] if pa.types.is_fixed_size_list(t) else [1]
        base = t.value_type if pa.types.is_list(t) or pa.types.is_fixed_size_list(t) else t
        out[name] = {"dtype": "bool" if pa.types.is_boolean(base) else str(base), "shape": width, "names": None}
    return out


def _flagged(ds: Dataset, severity: str) -> dict[int, list[str]]:
    rows = ds.sql("SELECT episode_index, list(DISTINCT metric ORDER BY metric) AS metrics FROM flags "
                  "WHERE scope = 'episode' AND episode_index IS NOT NULL AND list_contains($s, severity) "
                  "GROUP BY episode_index", params={"s": list(SEVERITIES[severity])}).to_dicts()
    return {int(r["episode_index"]): r["metrics"] for r in rows}


def _counts(report: dict) -> dict[str, int]:
    out: dict[str, int] = {}
    for f in report["findings"]:
        if f["check"] in REPAIRS:
            out[f["check"]] = out.get(f["check"], 0) + 1
    return out


def plan(ds: Dataset, drop_episodes: list[int] | None, drop_flagged: str | None,
         keep_missing_videos: bool, to_version: str | None = None) -> dict:
    """Which episodes stay, which go and why, and which video features are dropped."""
    if ds.info["format"] != "lerobot":
        raise BadInput(ds.info["source"], f"is {ds.info['format']}, not LeRobot: fix repairs LeRobot metadata "
                                          "(calibra prune --keep 1 --export DIR writes any source as LeRobot v3.0)")
    if drop_flagged is not None and drop_flagged not in SEVERITIES:
        raise BadInput(drop_flagged, f"--drop-flagged is one of {', '.join(SEVERITIES)}")
    episodes = sorted(int(r["episode_index"]) for r in ds.sql("SELECT episode_index FROM episodes").to_dicts())
    unknown = sorted(set(drop_episodes or []) - set(episodes))
    if unknown:
        raise BadInput(ds.info["source"], f"--drop-episodes {unknown[0]}: no such episode (the data holds "
                                          f"{len(episodes)}: {episodes[0]}..{episodes[-1]})")
    dropped = {e: ["asked (--drop-episodes)"] for e in drop_episodes or []}
    if drop_flagged:
        for e, metrics in _flagged(ds, drop_flagged).items():
            dropped.setdefault(e, []).append(f"{drop_flagged} flag: {', '.join(metrics)}")
    root = Path(ds.info["root"])
    info = json.loads((root / layout.INFO_PATH).read_text())
    version = "v3.0" if ds.info["format_version"] == "v3.0" else "v2.1"
    if to_version not in (None, "v2.1", "v3.0"):
        raise BadInput(to_version, "--to-version is v2.1 or v3.0")
    kept = [e for e in episodes if e not in dropped]
    absent = {} if keep_missing_videos else missing_videos(root, info, version, kept)
    features_dropped = mostly_missing(absent, len(kept))
    for key, missing in absent.items():
        if key not in features_dropped:
            for e in missing:
                dropped.setdefault(e, []).append(f"no {key} video file")
    kept = [e for e in kept if e not in dropped]
    if not kept:
        raise BadInput(ds.info["source"], f"fix would drop all {len(episodes)} episodes "
                                          f"({next(iter(dropped.values()))[0]}, ...): drop fewer")
    return {"to_version": to_version or version, "kept": kept,
            "dropped": dict(sorted(dropped.items())), "features_dropped": features_dropped,
            "features_declared": undeclared_features(ds, info), "info": info}


def _swap_in(root: Path, fixed: Path, backup: Path) -> None:
    """The source folder becomes ``backup`` and the fixed copy takes its name: two renames."""
    os.replace(root, backup)
    try:
        os.replace(fixed, root)
    except OSError:
        os.replace(backup, root)
        raise


def fix(ds: Dataset, out=None, drop_episodes: list[int] | None = None, drop_flagged: str | None = None,
        in_place: bool = False, backup=None, keep_missing_videos: bool = False,
        to_version: str | None = None) -> dict:
    """Write the repaired dataset to ``out`` (or over the source with ``in_place``, the original kept
    whole in ``backup``), audit it, and return what changed (what `calibra fix --json` prints)."""
    import calibra

    root = Path(ds.info["root"])
    if in_place == (out is not None):
        raise BadInput(root, "fix writes either a new dataset (--out DIR) or over the source (--in-place), one of them")
    if in_place:
        stamp = time.strftime("%Y%m%dT%H%M%S")
        backup = Path(backup) if backup else root.with_name(f"{root.name}.calibra-backup-{stamp}")
        if backup.exists():
            raise BadInput(backup, "exists: choose another --backup")
        if backup.resolve().is_relative_to(root.resolve()):
            raise BadInput(backup, f"is inside the dataset {root}: the backup must sit outside it")
        if not backup.parent.is_dir():
            raise BadInput(backup, "has no parent folder to be written in")
    else:
        out = output.check_new(out)
    steps = plan(ds, drop_episodes, drop_flagged, keep_missing_videos, to_version)
    before = ds.audit()
    fixed = root if in_place else out
    features = {**steps["features_declared"], **{k: None for k in steps["features_dropped"]}}
    # The dataset and its manifest are written under a temporary name, then renamed (or swapped in).
    target = root.with_name(f".{root.name}.calibra-fix-{os.getpid()}") if in_place else None
    with output.building(target or out) as folder:
        written = ds.export(steps["kept"], folder, steps["to_version"], features=features)
        manifest = _manifest(ds, steps, written, fixed, backup if in_place else None)
        ws.write_json(folder / MANIFEST, manifest)
    if in_place:
        try:
            _swap_in(root, target, backup)
        except OSError as e:
            shutil.rmtree(target, ignore_errors=True)
            raise BadInput(backup, f"cannot take the original ({e.strerror}): choose a --backup on the same "
                                   "file system, outside the dataset") from None
        # The fixed copy lands under the source's workspace folder, whose catalog this process still
        # holds open: DuckDB would hand back the old database for that path, with the old findings.
        ds.close()
    with calibra.open(fixed, workspace=ds._workspace_root) as new:
        after = new.audit()
    counts_before, counts_after = _counts(before), _counts(after)
    manifest["findings"] = [{"check": c, "before": counts_before.get(c, 0), "after": counts_after.get(c, 0),
                             "repair": REPAIRS[c]} for c in REPAIRS if counts_before.get(c) or counts_after.get(c)]
    manifest["findings_after"] = [f for f in after["findings"] if f["check"] in REPAIRS]
    ws.write_json(fixed / MANIFEST, manifest)
    return manifest


def _manifest(ds: Dataset, steps: dict, written: dict, fixed: Path, backup: Path | None) -> dict:
    declared = steps["info"]
    new_info = json.loads((Path(written["path"]) / layout.INFO_PATH).read_text())
    return {
        "source": ds.info["source"], "path": str(fixed), "backup": str(backup) if backup else None,
        "codebase_version": written["codebase_version"],
        "info_json": {k: {"before": declared.get(k), "after": new_info.get(k)}
                      for k in ("total_episodes", "total_frames", "total_tasks", "splits")
                      if declared.get(k) != new_info.get(k)},
        "episodes_kept": len(steps["kept"]),
        "episodes_dropped": [{"episode_index": e, "why": "; ".join(why)} for e, why in steps["dropped"].items()],
        "video_features_dropped": steps["features_dropped"],
        "features_declared": sorted(steps["features_declared"]),
        "episode_map": {str(k): v for k, v in written["episode_map"].items()},
    }
