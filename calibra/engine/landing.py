"""Land a source into the workspace: episodes.parquet, findings.parquet and dataset.json.

dataset.json is written last, holding the source fingerprint, so an interrupted landing leaves
nothing a later run mistakes for a finished one. An unchanged fingerprint reuses everything.
"""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from calibra import __version__
from calibra.adapters import canonical, registry
from calibra.adapters.base import Landing
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import pa


@functools.cache
def findings_schema() -> pa.Schema:
    return pa.schema([
        ("scope", pa.string()), ("episode_index", pa.int64()), ("check", pa.string()),
        ("severity", pa.string()), ("message", pa.string()), ("file", pa.string()),
    ])


@dataclass
class Landed:
    folder: Path
    info: dict
    reused: bool
    remembered: dict | None = None  # the options of the last landing, reused because none were given


# Source options that must be a positive, finite number of their unit.
POSITIVE_OPTIONS = {"fps": "--fps", "split_gap_s": "--split-gap-s"}


def check_options(source: str, source_options: dict, gripper_dims, sigma_limit) -> None:
    """The landing options, checked before any work: one line naming the flag and the problem."""
    for name, flag in POSITIVE_OPTIONS.items():
        value = source_options.get(name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise BadInput(source, f"{flag} {value:g} must be a positive number")
    if sigma_limit is not None and not (math.isfinite(sigma_limit) and sigma_limit > 0):
        raise BadInput(source, f"--sigma-limit {sigma_limit:g} must be a positive number")
    if gripper_dims is not None and any(int(d) < 0 for d in gripper_dims):
        raise BadInput(source, "--gripper-dims are 0-based action dimensions: none can be negative")


def _check_gripper_dims(source: str, landing: Landing, gripper_dims) -> None:
    wide = [int(d) for d in gripper_dims or () if int(d) >= landing.action_dim]
    if wide:
        raise BadInput(source, f"--gripper-dims {','.join(map(str, wide))}: the action has {landing.action_dim} "
                               f"dimensions (0-{landing.action_dim - 1})")


def _given(options: dict) -> bool:
    return any(v is not None for k, v in options.items() if k != "source") or bool(options["source"])


def _display_name(resolved: registry.Resolved) -> str:
    if resolved.identity.startswith("hub:"):
        return resolved.identity[4:].replace("/", "__")
    return Path(resolved.identity).name


def _findings_table(landing: Landing) -> pa.Table:
    rows = [{"scope": f.scope, "episode_index": f.episode_index, "check": f.check, "severity": f.severity,
             "message": f.message, "file": f.file} for f in landing.findings]
    return pa.Table.from_pylist(rows, schema=findings_schema())


def _gripper_dims(landing: Landing, requested) -> list[int]:
    """0-based action dimensions that are grippers: as requested, else those named "gripper".

    Where the action has no names (a command array) but the state does and is as wide, the
    state's names say which dimension is which.
    """
    if requested is not None:
        return sorted({int(d) for d in requested})
    by_name = {f.name: f for f in landing.features}
    action, state = by_name.get(landing.action_key), by_name.get(landing.state_key)
    names = action.names if action else None
    if not names and state and state.names and len(state.names) == landing.action_dim:
        names = state.names
    return [i for i, name in enumerate(names or []) if "gripper" in name.lower()]


def _rates_differ(episodes: pa.Table) -> bool:
    rates = [r for r in episodes["fps"].to_pylist() if r]
    return bool(rates) and max(rates) > canonical.RATES_AGREE * min(rates)


def _dataset_json(resolved, landing: Landing, fingerprint: str, options: dict) -> dict:
    n_frames = sum(landing.episodes["n_frames"].to_pylist())
    return {
        "calibra_version": __version__,
        "source": resolved.source,
        "identity": resolved.identity,
        "root": str(landing.root),
        "format": landing.format,
        "format_version": landing.format_version,
        "revision": landing.revision,
        "fingerprint": fingerprint,
        "options": options,
        "fps": landing.fps,
        # Where the episodes run at different rates (each episode's own in episodes.parquet), no
        # single rate is declared: the clock metrics measure each episode against its own.
        "rates_differ": _rates_differ(landing.episodes),
        "robot": landing.robot,
        "control_mode": "unknown",
        "features": [asdict(f) for f in landing.features],
        "action_key": landing.action_key,
        "state_key": landing.state_key,
        "key_notes": landing.key_notes,
        "gripper_dims": _gripper_dims(landing, options.get("gripper_dims")),
        "action_dim": landing.action_dim,
        "state_dim": landing.state_dim,
        "image_columns": landing.image_columns,
        "n_episodes": landing.episodes.num_rows,
        "n_frames": n_frames,
        "declared": landing.declared,
        "steps": {
            "files": [str(p) for p in landing.data_files],
            "columns": landing.columns,
            "extra_columns": landing.extra_columns,
            "union_by_name": landing.union_by_name,
        },
        "landed_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _landed_files(folder: Path, landing: Landing) -> list[str]:
    """What landing wrote, relative to the folder: episodes, findings and any steps/ it converted."""
    written = [str(p.relative_to(folder)) for p in map(Path, landing.data_files) if folder in p.parents]
    return [ws.EPISODES_PARQUET, ws.FINDINGS_PARQUET, *written]


def _swap_steps(folder: Path, staging: Path, landing: Landing) -> None:
    """Move freshly written steps/ into place (or drop the old one when this format writes none)."""
    final = folder / ws.STEPS_DIR
    old = folder / f".{ws.STEPS_DIR}.old-{os.getpid()}"
    if final.exists():
        os.replace(final, old)
    written = [p for p in landing.data_files if staging in p.parents]
    if written:
        os.replace(staging, final)
        landing.data_files = [final / p.relative_to(staging) if p in written else p for p in landing.data_files]
    shutil.rmtree(old, ignore_errors=True)


def land(source: str, workspace=None, action_key: str | None = None, state_key: str | None = None,
         on_step=None, gripper_dims=None, sigma_limit: float | None = None,
         source_options: dict | None = None, mapper=None) -> Landed:
    """Land ``source`` (or reuse its landing) and return its workspace folder and dataset.json.

    Args:
        source: a local dataset or a Hub ID.
        workspace: overrides $CALIBRA_HOME.
        action_key, state_key: the source columns to use as ``action`` and ``state``.
        on_step: called with a description of each long step (and ``done``/``total`` where counted).
        gripper_dims: 0-based action dimensions that are grippers (default: named "gripper").
        sigma_limit: the jerk-spike threshold in MADs (default 5).
        source_options: ``format`` to force an adapter, and that adapter's own options (``fps``,
            ``obs_key_pos``, ``state_topic``, …); None values are unset.
        mapper: the Ray engine, to run an adapter's per-file work on shards of files.
    """
    source_options = {k: v for k, v in (source_options or {}).items() if v is not None}
    check_options(source, source_options, gripper_dims, sigma_limit)
    resolved = registry.resolve(source, source_options.get("format"))
    folder = ws.dataset_folder(ws.home(workspace), resolved.identity, _display_name(resolved))
    options = {"action_key": action_key, "state_key": state_key,
               "gripper_dims": sorted(gripper_dims) if gripper_dims is not None else None,
               "sigma_limit": sigma_limit, "source": source_options}
    fingerprint = resolved.fingerprint()
    info_path = folder / ws.DATASET_JSON
    previous = json.loads(info_path.read_text()) if info_path.exists() else None
    remembered = None
    if previous and not _given(options) and _given(previous.get("options") or {"source": {}}):
        # No option given: the source is read as it was last landed (the command says so).
        options = remembered = previous["options"]
        source_options = options["source"]
        resolved = registry.resolve(source, source_options.get("format"))
    if (previous and previous.get("fingerprint") == fingerprint and previous.get("options") == options
            and ws.stamps_match(folder, previous.get("landing_stamps"))):
        return Landed(folder, previous, reused=True, remembered=remembered)
    if on_step:
        on_step(f"landing {source}")
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    staging = ws.temp_folder(folder, f".{ws.STEPS_DIR}.")
    adapter_options = {k: v for k, v in source_options.items() if k != "format"}
    try:
        landing = resolved.land(steps_dir=staging, action_key=options["action_key"],
                                state_key=options["state_key"], on_step=on_step, mapper=mapper, **adapter_options)
        _check_gripper_dims(source, landing, options["gripper_dims"])
        # From here the old landing is no longer valid: without dataset.json nothing reuses it.
        info_path.unlink(missing_ok=True)
        _swap_steps(folder, staging, landing)
    except BaseException:
        if created:  # a first landing that failed leaves no folder behind
            shutil.rmtree(folder, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    ws.write_parquet(folder / ws.EPISODES_PARQUET, landing.episodes)
    ws.write_parquet(folder / ws.FINDINGS_PARQUET, _findings_table(landing))
    info = _dataset_json(resolved, landing, fingerprint, options)
    info["landing_stamps"] = ws.stamps(folder, _landed_files(folder, landing))
    ws.write_json(info_path, info)
    return Landed(folder, info, reused=False, remembered=remembered)
