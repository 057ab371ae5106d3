"""Which files of a recording folder make its episodes, and whether each is complete.

A file is complete when its size and time have not changed for a moment (the session's
settle time) and it reads as finished: a Parquet file has its footer, JSON parses, every JSON
line ends, an MP4 has its index, an HDF5 file opens (its writer holds a lock until it closes it;
on a file system without HDF5's locks, HDF5_USE_FILE_LOCKING=FALSE, only the settle time guards
it), an MCAP bag ends with MCAP's magic. LeRobot's meta/ must also agree with its data (the
recorder writes the episode's frames first, then its meta lines), so an episode is never read
before its recorder is done.
"""

import json
import os
from pathlib import Path

from calibra.adapters import lerobot_layout as layout

HDF5_SUFFIXES = (".hdf5", ".h5", ".he5")
MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_lerobot(root: Path) -> bool:
    return (root / layout.INFO_PATH).is_file()


def recording_files(root: Path) -> list[Path]:
    """The files whose completion matters: LeRobot's data and meta, else HDF5 and MCAP files."""
    if root.is_file():
        return [root]
    if not root.is_dir():
        return []
    if is_lerobot(root):
        # videos/ too: LeRobot encodes an episode's videos between its frames and its meta/ lines
        found = [*root.glob("data/**/*.parquet"), *root.glob("meta/**/*.parquet"), *root.glob("meta/*.json"),
                 *root.glob("meta/*.jsonl"), *root.glob("videos/**/*.mp4")]
    else:
        found = [p for p in root.rglob("*") if p.suffix.lower() in (*HDF5_SUFFIXES, ".mcap")]
    return sorted(p for p in found if p.is_file() and not p.name.startswith("."))


def stat(paths: list[Path]) -> dict[Path, tuple[int, int]]:
    out = {}
    for p in paths:
        try:
            st = os.stat(p)
        except OSError:
            continue
        out[p] = (st.st_size, st.st_mtime_ns)
    return out


def unfinished(path: Path) -> str | None:
    """None when ``path`` reads as a finished file; else why it does not (yet)."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            try:
                pq.read_metadata(path)
            except Exception:  # pyarrow raises ArrowInvalid / OSError for a file without its footer
                return "has no Parquet footer yet (its writer has not closed it)"
        elif suffix == ".json":
            json.loads(path.read_text())
        elif suffix == ".jsonl":
            text = path.read_text()
            if text and not text.endswith("\n"):
                return "ends inside a line"
            for line in text.splitlines():
                json.loads(line)
        elif suffix in HDF5_SUFFIXES:
            import h5py

            try:
                h5py.File(path, "r").close()
            except OSError:
                return "cannot be opened yet (its writer still holds it)"
        elif suffix == ".mp4":
            from calibra.adapters.mp4_frames import video_frames

            if video_frames(path) is None:
                return "has no MP4 index yet (its encoder has not finished it)"
        elif suffix == ".mcap":
            with open(path, "rb") as fh:
                fh.seek(max(0, path.stat().st_size - len(MCAP_MAGIC)))
                if fh.read() != MCAP_MAGIC:
                    return "has no MCAP footer yet (its recorder has not closed the bag)"
    except json.JSONDecodeError:
        return "is not complete JSON yet"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    return None


def lerobot_disagreement(root: Path) -> str | None:
    """None when meta/info.json's episode count matches the data; else what disagrees. v2.x: the
    episode files and episodes.jsonl; v3.0: the rows of meta/episodes."""
    try:
        info = json.loads((root / layout.INFO_PATH).read_text())
    except (OSError, json.JSONDecodeError):
        return "meta/info.json is not readable yet"
    declared = info.get("total_episodes")
    if str(info.get("codebase_version", "")).startswith("v3"):
        import pyarrow.parquet as pq

        try:
            rows = sum(pq.read_metadata(p).num_rows for p in root.glob(f"{layout.EPISODES_DIR}/**/*.parquet"))
        except Exception:  # a meta/episodes file still being written
            return "meta/episodes is still being written"
        return None if rows == declared else f"meta/info.json declares {declared} episodes, meta/episodes holds {rows}"
    files = len(list(root.glob("data/**/episode_*.parquet")))
    try:
        lines = sum(1 for line in (root / layout.EPISODES_JSONL).read_text().splitlines() if line.strip())
    except OSError:
        lines = 0
    if files == lines == declared:
        return None
    return f"meta/info.json declares {declared} episodes, data/ holds {files} files, episodes.jsonl {lines} lines"
