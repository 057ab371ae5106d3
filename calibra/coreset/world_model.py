"""The world-model strategy: a closed-form model of the dynamics, and the episodes it predicts worst.

Encoder: PCA of the standardised state (LATENT components). Predictor: ridge regression of the next
latent on the current latent and the standardised action. An episode the model predicts badly holds
dynamics the rest of the data does not explain: the most informative to keep, once it passed the
quality filter (a glitch is also unpredictable; that is what the filter is for).
"""

from __future__ import annotations

from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.lazy import np, pa
from calibra.reports.query import run_sql

LATENT = 8
RIDGE = 1e-3
WINDOW = 10  # frames over which a reason's "worst stretch" is averaged


def _matrix(column: pa.ChunkedArray) -> np.ndarray | None:
    values = column.combine_chunks()
    if values.null_count == len(values):
        return None
    lengths = values.value_lengths().to_numpy(zero_copy_only=False)
    width = int(lengths.max()) if len(lengths) else 0
    if width == 0 or (lengths != width).any():
        return None
    return values.flatten().to_numpy(zero_copy_only=False).astype(np.float64).reshape(len(values), width)


def _standardise(x: np.ndarray) -> np.ndarray:
    std = x.std(axis=0)
    return (x - x.mean(axis=0)) / np.where(std > 0, std, 1.0)


def prediction_errors(cat: Catalog, episodes: list[int]) -> dict[int, dict]:
    """episode_index -> {"error": mean squared next-latent error, "worst_frame": where it peaks}."""
    if not episodes:
        return {}
    table = run_sql(cat.con, catalog.render("coreset/episode_frames"), {"episodes": [int(e) for e in episodes]})
    ep = table["episode_index"].to_numpy()
    actions = _matrix(table["action"])
    states = _matrix(table["state"])
    if actions is None:
        return {}
    if states is None:  # no state: the model predicts the commands themselves
        states = actions
    s, a = _standardise(states), _standardise(actions)
    _, _, vt = np.linalg.svd(s - s.mean(axis=0), full_matrices=False)
    z = s @ vt[: min(LATENT, vt.shape[0])].T
    same = ep[1:] == ep[:-1]  # transitions inside an episode
    inputs = np.hstack([z[:-1], a[:-1], np.ones((len(z) - 1, 1))])[same]
    targets = z[1:][same]
    if len(inputs) == 0:
        return {}
    weights = np.linalg.solve(inputs.T @ inputs + RIDGE * np.eye(inputs.shape[1]), inputs.T @ targets)
    errors = ((inputs @ weights - targets) ** 2).sum(axis=1)
    owner = ep[1:][same]
    out = {}
    for e in np.unique(owner):
        mine = errors[owner == e]  # transition i: frame i to frame i + 1
        window = min(WINDOW, len(mine))
        smooth = np.convolve(mine, np.ones(window) / window, mode="valid")
        start = int(np.argmax(smooth))
        out[int(e)] = {"error": float(mine.mean()), "worst_frame": start, "worst_last_frame": start + window,
                       "n_frames": len(mine) + 1}
    return out


def reasons(errors: dict[int, dict], chosen: list[int]) -> dict[int, str]:
    """Why each chosen episode is there, in words."""
    median = float(np.median([e["error"] for e in errors.values()])) if errors else 0.0
    out = {}
    for e in chosen:
        info = errors.get(e)
        if info is None:
            continue
        times = f"{info['error'] / median:.1f}x the median episode" if median > 0 else "above every other"
        if info["worst_frame"] == 0 and info["worst_last_frame"] == info["n_frames"] - 1:
            where = f"over all its {info['n_frames']} frames"  # shorter than the window
        else:
            where = f"worst around frames {info['worst_frame']}-{info['worst_last_frame']}"
        out[e] = f"next-state prediction error {info['error']:.3g} ({times}), {where}"
    return out
