"""The built-in demo dataset: a simulated arm with planted defects, written under the workspace."""

import json
import shutil
from pathlib import Path

from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.synth.arm import simulate_dataset
from calibra.synth.lerobot_writer import write_lerobot_v21

PARAMS_FILE = "calibra_demo.json"


DEFAULTS = {"n_episodes": 60, "n_frames": 250, "dim": 7, "fps": 50.0, "seed": 0, "image_bytes": 0, "generator": 1}


def demo_name(params: dict) -> str:
    """``calibra_demo`` for the default demo; a demo with other options is another dataset, in a
    folder of its own (``calibra_demo-episodes5-seed3``), so it never replaces the default one."""
    changed = [f"{k.removeprefix('n_').replace('_', '')}{v:g}" if isinstance(v, float) else
               f"{k.removeprefix('n_').replace('_', '')}{v}" for k, v in params.items() if DEFAULTS.get(k) != v]
    return "-".join(["calibra_demo", *changed])


def build_demo(workspace=None, n_episodes: int = 60, n_frames: int = 250, dim: int = 7, fps: float = 50.0,
               seed: int = 0, image_bytes: int = 0, out: Path | None = None) -> Path:
    """Write the demo dataset (or reuse it when the same parameters wrote it) and return its folder.

    Args:
        workspace: the workspace root; the demo goes to ``<workspace>/demo/calibra_demo``.
        n_episodes, n_frames, dim, fps, seed: see :func:`calibra.synth.simulate_dataset`.
        image_bytes: bytes per frame of an embedded image column (0 for none).
        out: write here instead of under the workspace.

    Returns:
        The dataset folder, a LeRobot v2.1 dataset with ``calibra_defects.json`` beside meta/.
    """
    params = {"n_episodes": n_episodes, "n_frames": n_frames, "dim": dim, "fps": fps, "seed": seed,
              "image_bytes": image_bytes, "generator": 1}
    root = Path(out) if out else ws.home(workspace) / ws.DEMO_DIR / demo_name(params)
    marker = root / PARAMS_FILE
    if marker.exists() and json.loads(marker.read_text()) == params:
        return root
    if root.exists() and not marker.exists():
        raise BadInput(root, "exists and is not a calibra demo: choose another --out")
    # Build beside the target and rename, so an interrupted demo never looks finished.
    tmp = root.with_name(f".{root.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    episodes = simulate_dataset(n_episodes, n_frames, dim, fps, seed)
    write_lerobot_v21(episodes, tmp, fps=fps, image_bytes=image_bytes, seed=seed)
    (tmp / PARAMS_FILE).write_text(json.dumps(params))
    shutil.rmtree(root, ignore_errors=True)
    tmp.rename(root)
    return root
