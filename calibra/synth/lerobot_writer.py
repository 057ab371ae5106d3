"""Write simulated episodes as a LeRobot v2.1 dataset (one Parquet file per episode)."""

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from calibra.adapters import lerobot_layout as layout
from calibra.synth.arm import Episode

IMAGE_KEY = "observation.images.front"


def _feature(dtype: str, shape: list[int], names) -> dict:
    return {"dtype": dtype, "shape": shape, "names": names}


def _stats(values: np.ndarray) -> dict:
    values = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    return {"min": values.min(0).tolist(), "max": values.max(0).tolist(), "mean": values.mean(0).tolist(),
            "std": values.std(0).tolist(), "count": [int(len(values))]}


def _image_column(rng: np.random.Generator, n_frames: int, n_bytes: int) -> pa.Array:
    # LeRobot stores embedded images as struct<bytes, path>; random bytes do not compress, so the
    # file really is as large as a dataset with that many image bytes per frame.
    blob = rng.bytes(n_frames * n_bytes)
    data = pa.array([blob[i * n_bytes : (i + 1) * n_bytes] for i in range(n_frames)], type=pa.binary())
    paths = pa.array([None] * n_frames, type=pa.string())
    return pa.StructArray.from_arrays([data, paths], names=["bytes", "path"])


def write_lerobot_v21(
    episodes: list[Episode],
    root: Path,
    fps: float = 50.0,
    image_bytes: int = 0,
    robot_type: str = "calibra_sim_arm",
    seed: int = 0,
) -> Path:
    """Write ``episodes`` under ``root`` in LeRobot's v2.1 layout.

    Args:
        episodes: from :func:`calibra.synth.simulate_dataset`.
        root: the dataset folder to create.
        fps: the rate written to meta/info.json.
        image_bytes: bytes per frame of an embedded image column; 0 for none.
        robot_type: written to meta/info.json.
        seed: for the image bytes.

    Returns:
        ``root``. A ``calibra_defects.json`` beside meta/ lists the planted defects.
    """
    root = Path(root)
    (root / "meta").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    dim = episodes[0].action.shape[1]
    names = [f"joint_{i}" for i in range(dim - 1)] + ["gripper"]
    tasks = sorted({ep.task for ep in episodes})
    task_index = {t: i for i, t in enumerate(tasks)}
    chunks_size = 1000

    global_index = 0
    episode_stats = []
    for ep in episodes:
        n = len(ep.timestamp)
        columns = {
            "action": pa.FixedSizeListArray.from_arrays(pa.array(ep.action.ravel(), pa.float32()), dim),
            "observation.state": pa.FixedSizeListArray.from_arrays(
                pa.array(ep.state.ravel(), pa.float32()), dim
            ),
            "timestamp": pa.array(ep.timestamp.astype(np.float32)),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "episode_index": pa.array(np.full(n, ep.index, dtype=np.int64)),
            "index": pa.array(np.arange(global_index, global_index + n, dtype=np.int64)),
            "task_index": pa.array(np.full(n, task_index[ep.task], dtype=np.int64)),
        }
        if image_bytes:
            columns[IMAGE_KEY] = _image_column(rng, n, image_bytes)
        global_index += n
        episode_stats.append({"episode_index": ep.index, "stats": {
            "action": _stats(ep.action), "observation.state": _stats(ep.state),
            "timestamp": _stats(ep.timestamp)}})
        path = root / layout.V21_DATA_PATH.format(
            episode_chunk=ep.index // chunks_size, episode_index=ep.index
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.table(columns), path)

    features = {
        "action": _feature("float32", [dim], names),
        "observation.state": _feature("float32", [dim], names),
        "timestamp": _feature("float32", [1], None),
        "frame_index": _feature("int64", [1], None),
        "episode_index": _feature("int64", [1], None),
        "index": _feature("int64", [1], None),
        "task_index": _feature("int64", [1], None),
    }
    if image_bytes:
        features[IMAGE_KEY] = _feature("image", [64, 64, 3], ["height", "width", "channels"])
    info = {
        "codebase_version": "v2.1",
        "robot_type": robot_type,
        "total_episodes": len(episodes),
        "total_frames": global_index,
        "total_tasks": len(tasks),
        "total_videos": 0,
        "total_chunks": (max(ep.index for ep in episodes) // chunks_size) + 1,
        "chunks_size": chunks_size,
        "fps": fps,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": layout.V21_DATA_PATH,
        "video_path": None,
        "features": features,
    }
    (root / layout.INFO_PATH).write_text(json.dumps(info, indent=2))
    with open(root / layout.EPISODES_JSONL, "w") as f:
        for ep in episodes:
            f.write(json.dumps({"episode_index": ep.index, "tasks": [ep.task], "length": len(ep.timestamp)}))
            f.write("\n")
    with open(root / layout.TASKS_JSONL, "w") as f:
        for t in tasks:
            f.write(json.dumps({"task_index": task_index[t], "task": t}) + "\n")
    with open(root / layout.EPISODES_STATS_JSONL, "w") as f:
        for row in episode_stats:
            f.write(json.dumps(row) + "\n")
    all_action = np.concatenate([ep.action for ep in episodes])
    all_state = np.concatenate([ep.state for ep in episodes])
    all_ts = np.concatenate([ep.timestamp for ep in episodes])
    stats = {"action": _stats(all_action), "observation.state": _stats(all_state), "timestamp": _stats(all_ts)}
    (root / layout.STATS_JSON).write_text(json.dumps(stats, indent=2))
    manifest = {
        str(ep.index): {"defects": ep.defects, "detail": ep.detail} for ep in episodes if ep.defects
    }
    (root / "calibra_defects.json").write_text(json.dumps(manifest, indent=2))
    return root
