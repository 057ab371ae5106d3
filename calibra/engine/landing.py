"""Land a source into the workspace: episodes.parquet, findings.parquet and dataset.json.

dataset.json is written last, holding the source fingerprint, so an interrupted landing leaves
nothing a later run mistakes for a finished one. An unchanged fingerprint reuses everything.
"""

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import pyarrow as pa

from calibra import __version__
from calibra.adapters import registry
from calibra.adapters.base import Landing
from calibra.engine import workspace as ws

FINDINGS_SCHEMA = pa.schema([
    ("scope", pa.string()), ("episode_index", pa.int64()), ("check", pa.string()),
    ("severity", pa.string()), ("message", pa.string()), ("file", pa.string()),
])


@dataclass
class Landed:
    folder: Path
    info: dict
    reused: bool


def _display_name(resolved: registry.Resolved) -> str:
    if resolved.identity.startswith("hub:"):
        return resolved.identity[4:].replace("/", "__")
    return Path(resolved.identity).name


def _findings_table(landing: Landing) -> pa.Table:
    rows = [{"scope": f.scope, "episode_index": f.episode_index, "check": f.check, "severity": f.severity,
             "message": f.message, "file": f.file} for f in landing.findings]
    return pa.Table.from_pylist(rows, schema=FINDINGS_SCHEMA)


def _gripper_dims(landing: Landing, requested) -> list[int]:
    """0-based action dimensions that are grippers: as requested, else those named "gripper"."""
    if requested is not None:
        return sorted({int(d) for d in requested})
    action = next((f for f in landing.features if f.name == landing.action_key), None)
    return [i for i, name in enumerate((action.names if action else None) or []) if "gripper" in name.lower()]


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


def land(source: str, workspace=None, action_key: str | None = None, state_key: str | None = None,
         on_step=None, gripper_dims=None, sigma_limit: float | None = None) -> Landed:
    """Land ``source`` (or reuse its landing) and return its workspace folder and dataset.json.

    Args:
        source: a local dataset or a Hub ID.
        workspace: overrides $CALIBRA_HOME.
        action_key, state_key: the source columns to use as ``action`` and ``state``.
        on_step: called with a description of each long step.
        gripper_dims: 0-based action dimensions that are grippers (default: named "gripper").
        sigma_limit: the jerk-spike threshold in MADs (default 5).
    """
    resolved = registry.resolve(source)
    folder = ws.dataset_folder(ws.home(workspace), resolved.identity, _display_name(resolved))
    options = {"action_key": action_key, "state_key": state_key,
               "gripper_dims": sorted(gripper_dims) if gripper_dims is not None else None,
               "sigma_limit": sigma_limit}
    fingerprint = resolved.fingerprint()
    info_path = folder / ws.DATASET_JSON
    if info_path.exists():
        previous = json.loads(info_path.read_text())
        if previous.get("fingerprint") == fingerprint and previous.get("options") == options:
            return Landed(folder, previous, reused=True)
    if on_step:
        on_step(f"landing {source}")
    landing = resolved.land(action_key=action_key, state_key=state_key)
    folder.mkdir(parents=True, exist_ok=True)
    ws.write_parquet(folder / ws.EPISODES_PARQUET, landing.episodes)
    ws.write_parquet(folder / ws.FINDINGS_PARQUET, _findings_table(landing))
    info = _dataset_json(resolved, landing, fingerprint, options)
    ws.write_json(info_path, info)
    return Landed(folder, info, reused=False)
