"""A LeRobot dataset's videos: where each episode's file is, and whether each camera holds as
many frames as the episode has rows (a camera that dropped frames, or stopped, while the arm kept
recording). v2.x: counted from each mp4's sample table; v3.0: from meta/episodes' time range."""

from __future__ import annotations

import functools
import os
from pathlib import Path

from calibra.adapters import lerobot_layout as layout
from calibra.adapters.base import WARNING, Finding
from calibra.adapters.mp4_frames import video_frames
from calibra.lazy import pq

FRAME_SLACK = 1  # an encoder's rounding at either end, not a lost stream


def video_keys(info: dict) -> list[str]:
    return [k for k, f in (info.get("features") or {}).items() if f.get("dtype") == "video"]


def video_ranges(root: Path) -> dict[int, dict]:
    """episode_index -> its videos/<key>/... columns in the source's meta/episodes (v3.0)."""
    out = {}
    for p in sorted((root / layout.EPISODES_DIR).rglob("*.parquet")):
        t = pq.read_table(p)
        cols = [c for c in t.column_names if c.startswith("videos/")]
        for row in t.select(["episode_index", *cols]).to_pylist():
            out[int(row.pop("episode_index"))] = row
    return out


def video_path(info: dict, key: str, version: str, episode: int, ranges: dict) -> str:
    """The episode's video file of camera ``key``, relative to the dataset's root."""
    chunks = info.get("chunks_size") or 1000
    r = ranges.get(episode) or {}
    default = (layout.V30_VIDEO_PATH if version == "v3.0" else layout.V21_VIDEO_PATH)
    # Every key either layout's template may name: some v2.1 datasets carry v3.0-style keys.
    return (info.get("video_path") or default).format(
        video_key=key, episode_chunk=episode // chunks, episode_index=episode,
        chunk_index=r.get(f"videos/{key}/chunk_index", episode // chunks) or 0,
        file_index=r.get(f"videos/{key}/file_index") or 0)


@functools.lru_cache(maxsize=65536)
def _frames(path: str, size: int, mtime_ns: int) -> int | None:
    # Keyed by the file's size and time: a long-lived process (calibra watch) reads each file once.
    return video_frames(Path(path))


def frame_findings(root: Path, info: dict, version: str, lengths: dict[int, int], fps: float) -> list[Finding]:
    """A warning for each episode and camera whose video holds more or fewer frames than the
    episode's rows; episodes without the file are not judged here (see transforms.videos)."""
    keys = video_keys(info)
    if not keys:
        return []
    ranges = video_ranges(root) if version == "v3.0" else {}
    out = []
    for episode, rows in sorted(lengths.items()):
        for key in keys:
            if version == "v3.0":
                r = ranges.get(episode) or {}
                start, end = r.get(f"videos/{key}/from_timestamp"), r.get(f"videos/{key}/to_timestamp")
                frames = round((end - start) * fps) if start is not None and end is not None else None
                rel = video_path(info, key, version, episode, ranges)
            else:
                rel = video_path(info, key, version, episode, ranges)
                try:
                    st = os.stat(root / rel)
                except OSError:
                    continue
                frames = _frames(str(root / rel), st.st_size, st.st_mtime_ns)
            if frames is not None and abs(frames - rows) > FRAME_SLACK:
                out.append(Finding("video_frames", WARNING,
                                   f"camera {key} holds {frames} frames, the episode {rows} rows "
                                   f"({frames - rows:+d}): a dropped or stalled video stream",
                                   scope="episode", episode_index=episode, file=rel))
    return out
