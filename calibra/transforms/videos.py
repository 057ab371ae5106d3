"""Which of a LeRobot dataset's declared videos are on disk: many shared datasets declare video
features and ship none of the mp4 files, which LeRobot's loader then tries to fetch."""

import json
from pathlib import Path

from calibra.adapters import lerobot_layout as layout
from calibra.adapters.lerobot_videos import video_keys, video_path, video_ranges


def missing_videos(root: Path, info: dict, version: str, episodes: list[int]) -> dict[str, list[int]]:
    """video key -> the episodes of ``episodes`` whose video file is not there."""
    ranges = video_ranges(root) if version == "v3.0" else {}
    keys = video_keys(info)
    return {k: [e for e in episodes if not (root / video_path(info, k, version, e, ranges)).is_file()]
            for k in keys}


def mostly_missing(missing: dict[str, list[int]], n_episodes: int) -> list[str]:
    """The video features more than half of ``n_episodes`` have no file of (they go; where most
    episodes have the file, the episodes without it go instead)."""
    return sorted(k for k, episodes in missing.items() if 2 * len(episodes) > n_episodes)


def absent_features(ds) -> list[str]:
    """The video features of a landed LeRobot dataset that most of its episodes have no file of."""
    if ds.info["format"] != "lerobot":
        return []
    root = Path(ds.info["root"])
    info = json.loads((root / layout.INFO_PATH).read_text())
    episodes = [int(r["episode_index"]) for r in ds.sql("SELECT episode_index FROM episodes").to_dicts()]
    version = "v3.0" if ds.info["format_version"] == "v3.0" else "v2.1"
    return mostly_missing(missing_videos(root, info, version, episodes), len(episodes))
