"""Where a transform writes: a temporary folder beside its --out, renamed to it only once the
dataset and its manifest are both there, so an interrupted run leaves nothing that looks finished."""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

from calibra.coreset.export import check_destination
from calibra.engine import workspace as ws
from calibra.lazy import np


def check_new(out: Path) -> Path:
    """``out`` as a Path, refused (exit 3) where it exists and is not an empty folder."""
    return check_destination(out, None, "--out")


def write_npz(folder: Path, episodes: dict[int, dict[str, np.ndarray]]) -> None:
    """One ``episode_NNNNNN.npz`` per episode in a new ``folder``, each holding that episode's arrays."""
    folder.mkdir()
    for episode, arrays in episodes.items():
        np.savez(folder / f"episode_{episode:06d}.npz", **arrays)


@contextmanager
def building(out: Path):
    """Yield a fresh temporary path beside ``out`` (not yet created); rename it to ``out`` when the
    block ends without error, remove it when it does not."""
    out = check_new(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = ws.temp_path_beside(out)
    try:
        yield tmp
        if out.exists():
            out.rmdir()  # an empty folder the user made for it
        os.replace(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
