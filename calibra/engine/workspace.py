"""The workspace layout (DESIGN.md) and writes that never leave a half-written file behind."""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from pathlib import Path

from calibra.lazy import pa, pq

HOME_ENV = "CALIBRA_HOME"
DEFAULT_HOME = "~/.cache/calibra"
DATASETS_DIR = "datasets"
DATASET_JSON = "dataset.json"
EPISODES_PARQUET = "episodes.parquet"
FINDINGS_PARQUET = "findings.parquet"
EPISODE_METRICS_PARQUET = "episode_metrics.parquet"
DATASET_METRICS_PARQUET = "dataset_metrics.parquet"
NEAR_DUPLICATES_PARQUET = "near_duplicates.parquet"
EPISODE_NEIGHBOURS_PARQUET = "episode_neighbours.parquet"
CORESET_PARQUET = "coreset.parquet"  # written by calibra prune
CATALOG_DB = "calibra.duckdb"
STEPS_DIR = "steps"
DEMO_DIR = "demo"
HISTORY_DIR = "history"  # calibra run: append-only, one folder per run
OUTCOMES_DIR = "outcomes"  # calibra predict --record-outcome: append-only, one file per outcome
PREDICTOR_DIR = "predictor"  # calibra calibrate: the fitted weights, versioned


def home(workspace: str | Path | None = None) -> Path:
    """The workspace root: ``workspace``, else $CALIBRA_HOME, else ~/.cache/calibra."""
    root = Path(workspace or os.environ.get(HOME_ENV) or DEFAULT_HOME).expanduser()
    return root


def dataset_folder(root: Path, identity: str, display_name: str) -> Path:
    """``datasets/<name>-<fingerprint8>``: one folder per source location."""
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", display_name).strip("_") or "dataset"
    digest = hashlib.sha256(identity.encode()).hexdigest()[:8]
    return root / DATASETS_DIR / f"{name}-{digest}"


def is_landed(folder: Path) -> bool:
    """Whether ``folder``'s landing finished (its dataset.json and catalog exist)."""
    return (folder / DATASET_JSON).is_file() and (folder / CATALOG_DB).is_file()


def landed_folders(root: Path) -> list[Path]:
    """Every dataset folder whose landing finished."""
    base = root / DATASETS_DIR
    if not base.is_dir():
        return []
    return sorted(p for p in base.iterdir() if is_landed(p))


def umask() -> int:
    """The process's umask. Linux shows it in /proc without changing it; elsewhere reading it means
    setting it, and it is put straight back."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a new file gets under the umask: calibra's files are created under a temporary
    name (mode 0600) and renamed, so they are given this one explicitly."""
    return 0o666 & ~umask()


def _temp_beside(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.fchmod(fd, file_mode())
    os.close(fd)
    return Path(tmp)


def temp_folder(parent: Path, prefix: str) -> Path:
    """A fresh temporary folder in ``parent`` with the umask's mode, for a writer that renames it."""
    tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix=".tmp", dir=parent))
    tmp.chmod(0o777 & ~umask())
    return tmp


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` under a temporary name, then rename: never half a file."""
    tmp = _temp_beside(Path(path))
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_json(path: Path, data) -> None:
    write_text(path, json.dumps(data, indent=2, default=str))


ROW_GROUP_BYTES = 16 * 2**20


def write_parquet(path: Path, table: pa.Table, metadata: dict | None = None) -> None:
    if metadata:
        existing = table.schema.metadata or {}
        table = table.replace_schema_metadata({**existing, **{k.encode(): json.dumps(v).encode()
                                                              for k, v in metadata.items()}})
    # No dictionary for list columns (vectors of floats): it never pays there, and building it took
    # 40 MB for the per-episode table of 2,000 episodes, and the file came out 8% larger.
    dictionary = [f.name for f in table.schema if not (pa.types.is_list(f.type) or pa.types.is_large_list(f.type))]
    # The writer holds a row group's encoded columns until the group ends: 65 MB for the 100 MB
    # per-episode table of 20,000 episodes as one group, 19 MB in groups of 2,000 (measured).
    rows = max(1, int(ROW_GROUP_BYTES * table.num_rows / table.nbytes)) if table.nbytes else None
    tmp = _temp_beside(path)
    try:
        pq.write_table(table, tmp, use_dictionary=dictionary, row_group_size=rows)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_parquet_metadata(path: Path, key: str):
    """A JSON value stored by :func:`write_parquet` in a file's key-value metadata."""
    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(key.encode())
    return json.loads(raw) if raw is not None else None


def stamps(folder: Path, names) -> dict[str, list[int]]:
    """Size and modification time of each file ``names`` (relative to ``folder``) that exists: what
    calibra wrote, so a file changed behind its back (a user's COPY … TO, an editor) is noticed."""
    out = {}
    for name in names:
        try:
            st = (folder / name).stat()
        except OSError:
            continue
        out[str(name)] = [st.st_size, st.st_mtime_ns]
    return out


def stamps_match(folder: Path, recorded: dict | None) -> bool:
    return bool(recorded) and stamps(folder, recorded) == recorded


def temp_path_beside(path: Path) -> Path:
    """A fresh temporary name in ``path``'s folder, for a writer that must rename at the end."""
    tmp = _temp_beside(path)
    tmp.unlink()
    return tmp
