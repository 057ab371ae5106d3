"""Write simulated episodes as a LeRobot v2.1 dataset (one Parquet file per episode)."""

from __future__ import annotations

import json
from pathlib import Path

from calibra.adapters import lerobot_layout as layout
from calibra.engine import workspace as ws
from calibra.lazy import np, pa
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


class LeRobotV21Writer:
    """A LeRobot v2.1 dataset written an episode at a time, in the order a recorder writes one:
    the episode's Parquet (under a temporary name, then renamed), its lines in episodes.jsonl and
    episodes_stats.jsonl, then meta/info.json with the new totals; stats.json at ``close``. A
    watcher sees each episode complete, never half of one."""

    def __init__(self, root: Path, fps: float, dim: int, image_bytes: int = 0,
                 robot_type: str = "calibra_sim_arm", seed: int = 0, chunks_size: int = 1000,
                 state_dim: int | None = None):
        self.root, self.fps, self.dim, self.image_bytes = Path(root), fps, dim, image_bytes
        self.state_dim = dim if state_dim is None else state_dim
        self.with_success = False  # next.success written (episodes that carry detail["success"])
        self.robot_type, self.chunks_size = robot_type, chunks_size
        self.rng = np.random.default_rng(seed)
        self.names = [f"joint_{i}" for i in range(dim - 1)] + ["gripper"]
        self.tasks: dict[str, int] = {}
        self.episodes: list[Episode] = []
        self.frames = 0
        (self.root / "meta").mkdir(parents=True, exist_ok=True)
        for name in (layout.EPISODES_JSONL, layout.EPISODES_STATS_JSONL):  # a new dataset, whatever was there
            (self.root / name).unlink(missing_ok=True)

    def table(self, ep: Episode) -> pa.Table:
        """The episode's frames as LeRobot stores them."""
        n = len(ep.timestamp)
        columns = {
            "action": pa.FixedSizeListArray.from_arrays(pa.array(ep.action.ravel(), pa.float32()), self.dim),
            "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(ep.state.ravel(), pa.float32()),
                                                                   self.state_dim),
            "timestamp": pa.array(ep.timestamp.astype(np.float32)),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "episode_index": pa.array(np.full(n, ep.index, dtype=np.int64)),
            "index": pa.array(np.arange(self.frames, self.frames + n, dtype=np.int64)),
            "task_index": pa.array(np.full(n, self.tasks.setdefault(ep.task, len(self.tasks)), dtype=np.int64)),
        }
        if self.image_bytes:
            columns[IMAGE_KEY] = _image_column(self.rng, n, self.image_bytes)
        if "success" in ep.detail:  # as LeRobot's gym recordings mark it: true from the frame it succeeds
            done = [False] * (n - 1) + [bool(ep.detail["success"])]
            columns["next.success"] = pa.array(done, pa.bool_())
            self.with_success = True
        return pa.table(columns)

    def path(self, ep: Episode) -> Path:
        return self.root / layout.V21_DATA_PATH.format(episode_chunk=ep.index // self.chunks_size,
                                                        episode_index=ep.index)

    def add(self, ep: Episode, table: pa.Table | None = None) -> Path:
        """Write one episode (``table``: its frames, when the caller built or wrote them)."""
        table = table if table is not None else self.table(ep)
        path = self.path(ep)
        ws.write_parquet(path, table)  # under a temporary name, then renamed
        self.record(ep)
        return path

    def record(self, ep: Episode) -> None:
        """The episode's meta/ lines and the new totals, once its Parquet is in place."""
        self.tasks.setdefault(ep.task, len(self.tasks))
        self.episodes.append(ep)
        self.frames += len(ep.timestamp)
        with open(self.root / layout.EPISODES_JSONL, "a") as f:
            f.write(json.dumps({"episode_index": ep.index, "tasks": [ep.task], "length": len(ep.timestamp)}) + "\n")
        with open(self.root / layout.EPISODES_STATS_JSONL, "a") as f:
            f.write(json.dumps({"episode_index": ep.index, "stats": {
                "action": _stats(ep.action), "observation.state": _stats(ep.state),
                "timestamp": _stats(ep.timestamp)}}) + "\n")
        with open(self.root / layout.TASKS_JSONL, "w") as f:
            for task, i in self.tasks.items():
                f.write(json.dumps({"task_index": i, "task": task}) + "\n")
        ws.write_json(self.root / layout.INFO_PATH, self.info())

    def info(self) -> dict:
        features = {
            "action": _feature("float32", [self.dim], self.names),
            "observation.state": _feature("float32", [self.state_dim],
                                          self.names if self.state_dim == self.dim else None),
            "timestamp": _feature("float32", [1], None),
            "frame_index": _feature("int64", [1], None),
            "episode_index": _feature("int64", [1], None),
            "index": _feature("int64", [1], None),
            "task_index": _feature("int64", [1], None),
        }
        if self.image_bytes:
            features[IMAGE_KEY] = _feature("image", [64, 64, 3], ["height", "width", "channels"])
        if self.with_success:
            features["next.success"] = _feature("bool", [1], None)
        n = len(self.episodes)
        return {
            "codebase_version": "v2.1",
            "robot_type": self.robot_type,
            "total_episodes": n,
            "total_frames": self.frames,
            "total_tasks": len(self.tasks),
            "total_videos": 0,
            "total_chunks": (max(ep.index for ep in self.episodes) // self.chunks_size) + 1 if n else 0,
            "chunks_size": self.chunks_size,
            "fps": self.fps,
            "splits": {"train": f"0:{n}"},
            "data_path": layout.V21_DATA_PATH,
            "video_path": None,
            "features": features,
        }

    def close(self) -> Path:
        """meta/stats.json over every episode written."""
        eps = self.episodes
        stats = {"action": _stats(np.concatenate([ep.action for ep in eps])),
                 "observation.state": _stats(np.concatenate([ep.state for ep in eps])),
                 "timestamp": _stats(np.concatenate([ep.timestamp for ep in eps]))}
        ws.write_json(self.root / layout.STATS_JSON, stats)
        return self.root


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
    writer = LeRobotV21Writer(root, fps, episodes[0].action.shape[1], image_bytes, robot_type, seed)
    for task in sorted({ep.task for ep in episodes}):  # task indices in name order
        writer.tasks[task] = len(writer.tasks)
    for ep in episodes:
        writer.add(ep)
    writer.close()
    manifest = {
        str(ep.index): {"defects": ep.defects, "detail": ep.detail} for ep in episodes if ep.defects
    }
    (Path(root) / "calibra_defects.json").write_text(json.dumps(manifest, indent=2))
    return Path(root)
