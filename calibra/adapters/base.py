"""What every adapter hands the engine: a description of the landed data, and what disagreed."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

from calibra.lazy import pa

# Files per DuckDB query over a dataset's files: DuckDB holds each file's reader state until its
# scan ends (20,000 files in one scan of the frames peaked 100 MB higher, and ran 3 s longer, than
# in groups of 2,000; the landing's per-episode counts, 206 MB against 106 MB).
FILES_PER_QUERY = 2000


def file_groups(files: list, size: int) -> list[list]:
    """``files`` in consecutive groups of ``size``, in order (one empty group for none)."""
    return [files[i: i + size] for i in range(0, len(files), size)] or [[]]

CRITICAL, WARNING, INFO = "critical", "warning", "info"


@dataclass
class Feature:
    name: str
    dtype: str
    shape: list[int]
    kind: str  # action | state | numeric | image | video | index | other
    names: list[str] | None = None


@dataclass
class Finding:
    """Something the adapter saw that disagrees with what the dataset says of itself."""

    check: str
    severity: str
    message: str
    scope: str = "dataset"  # dataset | episode | file
    episode_index: int | None = None
    file: str | None = None


@dataclass
class Landing:
    """A landed source: where its Parquet is and how its columns map to the canonical views."""

    source: str
    root: Path
    format: str
    format_version: str
    fps: float
    robot: str | None
    features: list[Feature]
    action_key: str
    state_key: str | None
    key_notes: list[str]
    data_files: list[Path]
    # Canonical column -> SQL expression over the source columns, for the steps view.
    columns: dict[str, str]
    extra_columns: list[str]
    image_columns: list[str]
    union_by_name: bool  # the data files' schemas differ: read them by column name
    episodes: pa.Table
    findings: list[Finding] = field(default_factory=list)
    declared: dict = field(default_factory=dict)
    revision: str | None = None
    action_dim: int | None = None
    state_dim: int | None = None


def file_key(path: Path) -> str:
    """A short key that changes whenever the file at ``path`` is rewritten."""
    st = path.stat()
    return hashlib.sha1(f"{path}|{st.st_size}|{st.st_mtime_ns}".encode()).hexdigest()[:16]


def tree_fingerprint(root: Path, folders: tuple[str, ...]) -> str:
    """Fingerprint of every file under ``root/<folder>``: relative paths, sizes, mtimes.

    Walks with os.scandir, whose entries carry their own stat on most systems: on a folder of
    2,000 episode files this is the warm audit's largest cost after the imports."""
    h = hashlib.sha256()

    def walk(path: str, relative: str) -> None:
        try:
            with os.scandir(path) as it:
                entries = sorted(it, key=lambda e: e.name)
        except OSError:
            return
        folders_here = []
        for entry in entries:
            try:
                is_folder = entry.is_dir()
            except OSError:
                is_folder = False
            if is_folder:
                folders_here.append(entry)
                continue
            try:
                st = entry.stat()  # follows a link, as Path.stat does
            except OSError:
                continue
            h.update(f"{relative}{entry.name}|{st.st_size}|{st.st_mtime_ns}\n".encode())
        for entry in folders_here:
            if not entry.is_symlink():  # as os.walk: a linked folder is listed, not entered
                walk(entry.path, f"{relative}{entry.name}{os.sep}")

    for folder in folders:
        base = root / folder
        if base.is_dir():
            inside = str(Path(folder))
            walk(str(base), "" if inside == "." else inside + os.sep)
    return h.hexdigest()
