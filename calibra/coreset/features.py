"""The features Stage 2 selects on: each episode's action trajectory resampled to 32 instants
(the ``action_signature`` column of the episode_features view), standardised per action dimension
over the dataset, then projected on its leading principal components."""

from __future__ import annotations

from calibra.engine.open import Catalog
from calibra.lazy import np
from calibra.metrics.neighbours import standardise_signatures
from calibra.reports.query import run_sql

FEATURE = "action_signature"
COMPONENTS = 16  # principal components kept: distances in 16-D take a sixth of the time of 96-D


def project(signatures: np.ndarray, components: int = COMPONENTS) -> np.ndarray:
    """Standardised signatures on their leading principal components; rows without a signature
    (an episode of one frame) sit at the origin, the dataset's mean behaviour."""
    z = standardise_signatures(signatures)
    z = np.where(np.isfinite(z), z, 0.0)
    if z.shape[0] < 2 or z.shape[1] == 0:
        return z
    centred = z - z.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return centred @ vt[: min(components, vt.shape[0])].T


def load(cat: Catalog) -> tuple[np.ndarray, np.ndarray]:
    """(episode indices, projected features) for every episode of the dataset."""
    table = run_sql(cat.con, f"SELECT episode_index, {FEATURE} FROM episode_features ORDER BY episode_index")
    ids = np.asarray(table["episode_index"].to_pylist(), dtype=np.int64)
    rows = table[FEATURE].to_pylist()
    width = max((len(r) for r in rows if r is not None), default=0)
    matrix = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        if r is not None and len(r) == width:
            matrix[i] = r
    return ids, project(matrix)
