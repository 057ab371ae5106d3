"""Where a transform writes: a temporary folder beside its --out, renamed to it only once the
dataset and its manifest are both there, so an interrupted run leaves nothing that looks finished."""

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

from calibra.engine import workspace as ws
from calibra.errors import BadInput


def check_new(out: Path) -> Path:
    """``out`` as a Path, refused (exit 3) where it exists and is not an empty folder."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise BadInput(out, "exists and is not empty: choose another --out")
    return out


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
