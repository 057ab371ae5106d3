"""What the transforms read: each episode's clock, actions and states as numpy arrays, in one
ordered pass over the steps view (image columns are never selected)."""

from __future__ import annotations

from dataclasses import dataclass

from calibra.dataset import Dataset
from calibra.engine import kernels
from calibra.lazy import np


@dataclass
class EpisodeArrays:
    episode: int
    t: np.ndarray  # (T,) seconds, float64
    action: np.ndarray | None  # (T, A) float64
    state: np.ndarray  # (T, S) float64; (T, 0) where the dataset has none
    complete: bool  # every frame has its action and state

    def role(self, name: str) -> np.ndarray | None:
        return self.action if name == "action" else self.state


def episodes(ds: Dataset):
    """Each episode's EpisodeArrays, in episode order."""
    table = ds.con.sql("SELECT episode_index, timestamp, action, state FROM steps "
                       "ORDER BY episode_index, frame_index").to_arrow_table()
    ep = table["episode_index"].to_numpy()
    t = table["timestamp"].to_numpy().astype(np.float64)
    action, action_ok, _ = kernels.list_rows(table["action"].combine_chunks(), None)
    state, state_ok, _ = kernels.list_rows(table["state"].combine_chunks(), None)
    starts = np.flatnonzero(np.r_[True, ep[1:] != ep[:-1]]) if ep.size else np.zeros(0, dtype=int)
    for a, b in zip(starts, np.r_[starts[1:], ep.size], strict=True):
        ok = action_ok[a:b].all() and (state is None or state_ok[a:b].all())
        yield EpisodeArrays(int(ep[a]), t[a:b], action[a:b].astype(np.float64) if action is not None else None,
                            state[a:b].astype(np.float64) if state is not None else np.zeros((b - a, 0)), bool(ok))
