"""Read a dataset's control mode from its frames: does the state move by the action's value (a
velocity or end-effector-delta command) or follow the action's steps (a position target)?

Per episode, :mod:`calibra.metrics.response` pairs each action dimension with the state dimension
whose step follows it most closely and says which reading fits; an episode reads velocity when
most of its paired dimensions do. The dataset reads velocity when most of the episodes read do.

Pairing every action dimension with every state dimension costs more than all the metrics
together on a wide arm (two readings of 14 dimensions against 14), so it runs once per catalog
build on a few episodes spread over the dataset, not per episode in the metrics pass: the mode
is the recording's, shared by its episodes.
"""

from __future__ import annotations

from pathlib import Path

from calibra.engine import catalog, kernels
from calibra.engine import workspace as ws
from calibra.lazy import np, pq
from calibra.metrics.frames import Constants, Options

SAMPLE = 16  # episodes read, evenly spaced over the dataset's episode numbers


def sample(episodes: list[int], size: int = SAMPLE) -> list[int]:
    """Up to ``size`` of ``episodes``, evenly spaced from the first to the last."""
    ordered = sorted(episodes)
    if len(ordered) <= size:
        return ordered
    return [ordered[int(i)] for i in np.linspace(0, len(ordered) - 1, size).round()]


def episode_readings(chunk: kernels.Chunk, options: Options) -> list[float]:
    """Each usable episode of the chunk: the share of its paired action dimensions whose state
    moves by the action's value (NaN where no dimension pairs)."""
    frames, _ = kernels.frames_for(chunk, ("action", "state"), options, Constants(), {})
    if frames is None:
        return []
    return frames.response.velocity_share().tolist()


def read(con, folder: Path, info: dict, episodes: list[int], options: Options) -> dict | None:
    """The control mode the frames show: ``mode`` (position or velocity), ``episodes`` read and
    how many of them read ``velocity_episodes``; None where no episode pairs a dimension (no
    state, or a state that does not follow the action)."""
    if not info.get("state_key") or not info.get("action_dim") or not info.get("state_dim"):
        return None
    chosen = sample(episodes)
    scan = _scan(folder, info, chosen)
    try:  # the chosen episodes' own files, where they hold no other episode: no filter to apply
        chunks = list(kernels.read_chunks(con, kernels.ROLES, None, scans=[scan])) if scan else None
    except kernels.Unordered:
        chunks = None
    if chunks is None:
        chunks = list(kernels.read_chunks(con, kernels.ROLES, chosen, ordered=True))
    shares = [s for chunk in chunks for s in episode_readings(chunk, options)]
    shares = [s for s in shares if s == s]  # NaN: an episode without a pair says nothing
    if not shares:
        return None
    velocity = sum(s > 0.5 for s in shares)
    return {"mode": "velocity" if velocity > len(shares) / 2 else "position",
            "episodes": len(shares), "velocity_episodes": velocity}


def _scan(folder: Path, info: dict, chosen: list[int]) -> dict | None:
    """The steps view's context over only the files of the ``chosen`` episodes, where
    episodes.parquet names them among the landed files and no other episode shares them (a
    LeRobot v2 folder read in place: a file per episode). Else None: the whole view, filtered,
    which opens every file (0.5 s over 2,000)."""
    if info["steps"].get("union_by_name", True):
        return None  # files whose schemas differ: a few of them might not bind the view's columns
    table = pq.read_table(folder / ws.EPISODES_PARQUET, columns=["episode_index", "source_file"])
    wanted, named, others = set(chosen), set(), set()
    for episode, names in zip(table["episode_index"].to_pylist(), table["source_file"].to_pylist(), strict=True):
        files = {str(Path(info["root"]) / name) for name in (names or "").split(";") if name}  # ;-joined
        (named if episode in wanted else others).update(files)
    if not named or named & others or not named <= set(info["steps"]["files"]):
        return None
    return {**catalog.view_context(folder, info), "files": sorted(named)}
