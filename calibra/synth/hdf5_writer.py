"""Simulated episodes written as HDF5 the way robomimic / Isaac Lab and ALOHA record them."""

from __future__ import annotations

import json
from pathlib import Path

from calibra.lazy import np
from calibra.synth.arm import Episode


def _image(rng: np.random.Generator, n: int, shape: tuple[int, ...]) -> np.ndarray:
    return rng.integers(0, 256, size=(n, *shape), dtype=np.uint8)


def write_robomimic(episodes: list[Episode], path: Path, fps: float | None = 50.0,
                    image_shape: tuple[int, ...] | None = None, compress_images: bool = True, seed: int = 0) -> Path:
    """One file, ``data/demo_N/{actions, obs/joint_pos, obs/joint_vel, obs/agentview_image}``.

    Args:
        episodes: from :func:`calibra.synth.simulate_dataset`; demo numbers are their indices.
        path: the .hdf5 file to create.
        fps: stored as env_args.env_kwargs.control_freq (None stores no rate, as Isaac Lab does).
        image_shape: (H, W, C) of a per-frame camera image, None for none.
        compress_images: store images gzip-compressed in one chunk per frame (else contiguous).
        seed: for the image pixels.
    """
    import h5py

    rng = np.random.default_rng(seed)
    env_kwargs = {"control_freq": fps} if fps else {}
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = json.dumps({"env_name": "CalibraSimArm", "type": 1, "env_kwargs": env_kwargs})
        data.attrs["total"] = int(sum(len(ep.action) for ep in episodes))
        for ep in episodes:
            demo = data.create_group(f"demo_{ep.index}")
            demo.attrs["num_samples"] = len(ep.action)
            demo.attrs["success"] = True
            demo.create_dataset("actions", data=ep.action)
            demo.create_dataset("obs/joint_pos", data=ep.state)
            demo.create_dataset("obs/joint_vel", data=np.gradient(ep.state, axis=0).astype(np.float32))
            demo.create_dataset("rewards", data=np.zeros(len(ep.action), np.float32))
            if image_shape:
                layout = {"chunks": (1, *image_shape), "compression": "gzip", "compression_opts": 1} \
                    if compress_images else {}
                demo.create_dataset("obs/agentview_image", data=_image(rng, len(ep.action), image_shape), **layout)
    return Path(path)


def write_aloha(episodes: list[Episode], folder: Path, image_shape: tuple[int, ...] | None = None,
                seed: int = 0) -> Path:
    """One file per episode, ``episode_N.hdf5`` with ``/action``, ``/observations/{qpos, qvel, images/top}``."""
    import h5py

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    for ep in episodes:
        with h5py.File(folder / f"episode_{ep.index}.hdf5", "w") as f:
            f.attrs["sim"] = True
            f.create_dataset("action", data=ep.action)
            f.create_dataset("observations/qpos", data=ep.state)
            f.create_dataset("observations/qvel", data=np.gradient(ep.state, axis=0).astype(np.float32))
            if image_shape:
                f.create_dataset("observations/images/top", data=_image(rng, len(ep.action), image_shape),
                                 chunks=(1, *image_shape), compression="gzip", compression_opts=1)
    return folder
