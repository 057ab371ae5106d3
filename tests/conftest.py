"""Shared fixtures: a private workspace per test, generated datasets, and the real data folder.

Real-data tests read ../shared/data (see its README) and skip, saying why, when it is absent.
"""

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

# pytest-xdist gives each worker COLUMNS=80, its terminal's width: the commands under test would read
# it as a terminal's and squeeze their tables, where their output here is a pipe's, which has none.
os.environ.pop("COLUMNS", None)

from calibra.synth import simulate_dataset, write_lerobot_v21

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
NO_SHARED_DATA = f"real datasets not found at {SHARED_DATA} (the shared/ folder beside the repository)"
EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def experiment(name: str):
    """The script experiments/<name>.py as a module, so a test runs the experiment's own code."""
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module

# Named dummy shapes for generated datasets.
DUMMY_EPISODES = 12
DUMMY_FRAMES = 80
DUMMY_DIM = 7
DUMMY_FPS = 50.0


@pytest.fixture(scope="session", autouse=True)
def _command_tree_built_once():
    """typer builds the click command tree from every command's signature on each
    CliRunner.invoke (16 ms, hundreds of times a run); the app does not change during a run, so it
    is built once per app, as the calibra command builds it once per process."""
    import typer.testing

    original = typer.testing._get_command
    built: dict[int, tuple] = {}

    def once(app):
        if id(app) not in built:
            built[id(app)] = (app, original(app))  # the app is held: its id is never reused
        return built[id(app)][1]

    typer.testing._get_command = once
    yield
    typer.testing._get_command = original


@pytest.fixture(autouse=True)
def _private_workspace(tmp_path, monkeypatch):
    """Every test lands into its own workspace and never sees the network or a real Hub cache."""
    monkeypatch.setenv("CALIBRA_HOME", str(tmp_path / "calibra_home"))
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_CACHE", str(tmp_path / "hf_cache"))
    monkeypatch.delenv("CALIBRA_DEBUG", raising=False)
    yield


@pytest.fixture
def home(tmp_path) -> Path:
    return Path(os.environ["CALIBRA_HOME"])


@pytest.fixture
def make_dataset(tmp_path):
    """Factory: write a generated LeRobot v2.1 dataset and return its folder."""
    counter = iter(range(1000))

    def factory(n_episodes=DUMMY_EPISODES, n_frames=DUMMY_FRAMES, dim=DUMMY_DIM, fps=DUMMY_FPS, seed=0,
                defects=None, image_bytes=0, name=None):
        episodes = simulate_dataset(n_episodes, n_frames, dim, fps, seed, defects=defects)
        root = tmp_path / (name or f"dataset_{next(counter)}")
        return write_lerobot_v21(episodes, root, fps=fps, image_bytes=image_bytes, seed=seed)

    return factory


def plant_nan(root: Path, episode: int, frame: int, dim: int) -> None:
    """Overwrite one action value of a generated LeRobot episode with NaN, in place."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    victim = next(root.rglob(f"episode_{episode:06d}.parquet"))
    t = pq.read_table(victim)
    a = np.array(t["action"].to_pylist(), dtype=np.float32)
    a[frame, dim] = np.nan
    t = t.set_column(t.column_names.index("action"), "action",
                     pa.FixedSizeListArray.from_arrays(pa.array(a.ravel()), a.shape[1]))
    pq.write_table(t, victim)


def shared_path(name: str) -> str:
    """The path of ``name`` under ../shared/data, or skip the test saying the folder is absent."""
    if not (SHARED_DATA / name).exists():
        pytest.skip(NO_SHARED_DATA)
    return str(SHARED_DATA / name)


def shared_datasets(prefix: str) -> list[Path]:
    if not SHARED_DATA.is_dir():
        return []
    return sorted(p for p in SHARED_DATA.iterdir() if p.is_dir() and p.name.startswith(prefix))


def real_dataset_params(prefix: str):
    """pytest params over real datasets, or one param that skips with the reason."""
    found = shared_datasets(prefix)
    if not found:
        return [pytest.param(None, marks=pytest.mark.skip(reason=NO_SHARED_DATA))]
    return [pytest.param(p, id=p.name) for p in found]


def delta_commands(length=300, seed=3):
    """A velocity command (3-D, band-limited like an operator's) and a 6-D state it does not match
    dimension by dimension: the hand it moves one frame later, the hand's previous position, an
    object at rest until the hand reaches it, and a gripper that closes against its limit."""
    rng = np.random.default_rng(seed)
    a = np.zeros((length, 3))
    for t in range(1, length):
        a[t] = 0.9 * a[t - 1] + rng.normal(0, 0.3, 3)
    hand = np.vstack([np.zeros((1, 3)), np.cumsum(a, axis=0)[:-1] * 0.01])
    previous = np.vstack([hand[:1], hand[:-1]])[:, :1]
    touched = length // 2
    obj = np.r_[np.zeros(touched), hand[touched:, 1] - hand[touched, 1]][:, None]
    gripper = np.minimum(np.arange(length) / 20.0, 1.0)[:, None]
    return a, np.hstack([hand, previous, obj, gripper])
