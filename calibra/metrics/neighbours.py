"""Distances between episodes in the standardised space of the ``action_signature`` feature:
near-duplicate pairs and each episode's nearest neighbour (the engine's pairs step)."""

import numpy as np

SIGNATURE_POINTS = 32  # instants per episode in action_signature


def standardise_signatures(signatures, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """Signatures (N, points * D) with each action dimension centred and scaled by its standard
    deviation over all episodes and instants. Per dimension, not per element: an element where
    every episode agrees (a gripper at rest at t=0) would otherwise blow noise up to a difference."""
    z = np.asarray(signatures, dtype=np.float64)
    n, width = z.shape
    cube = z.reshape(n, points, width // points) if width else z.reshape(n, 0, 0)
    finite = np.all(np.isfinite(z), axis=1)
    if finite.sum() == 0:
        return z
    mean = cube[finite].mean(axis=(0, 1))
    std = cube[finite].std(axis=(0, 1))
    return ((cube - mean) / np.where(std > 0, std, 1.0)).reshape(n, width)


BRUTE_FORCE_MAX = 20000
BLOCK_VALUES = 4_000_000  # distances per block (32 MB): the blocks' memory does not grow with the episodes


def _block_rows(n: int) -> int:
    return max(1, BLOCK_VALUES // max(n, 1))


def _pairs_within(x: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, of rows of ``x`` no farther apart than ``radius`` (a hair more, never
    less: the squared-norm expansion rounds; candidates are checked exactly afterwards)."""
    squared = np.einsum("ij,ij->i", x, x)
    limit = radius * radius * (1 + 1e-9) + 1e-12
    out = []
    rows_per_block = _block_rows(x.shape[0])
    for start in range(0, x.shape[0], rows_per_block):
        block = squared[start: start + rows_per_block, None] + squared[None, :] \
            - 2 * x[start: start + rows_per_block] @ x.T
        rows, cols = np.nonzero(block <= limit)
        rows = rows + start
        keep = cols > rows
        out += list(zip(rows[keep].tolist(), cols[keep].tolist(), strict=True))
    return sorted(out)


def _rms_space(signatures, points):
    z = standardise_signatures(signatures, points)
    keep = np.flatnonzero(np.all(np.isfinite(z), axis=1))
    return z[keep], keep, np.sqrt(max(z.shape[1], 1))  # RMS distance = Euclidean / sqrt(columns)


def near_duplicate_pairs(signatures: np.ndarray, threshold: float,
                         points: int = SIGNATURE_POINTS) -> list[tuple[int, int, float]]:
    """Pairs (i, j, distance), i < j, of episodes whose standardised signatures differ by less
    than ``threshold`` RMS.

    Candidates are the pairs within the threshold on at most 16 principal components (projected
    distances never exceed true ones, so no pair is missed), found by blocked distance matrices up
    to BRUTE_FORCE_MAX episodes and by a k-d tree beyond; each is then checked on the full vectors.
    """
    z, index, scale = _rms_space(signatures, points)
    if z.shape[0] < 2:
        return []
    k = min(16, z.shape[0], z.shape[1])
    _, _, vt = np.linalg.svd(z - z.mean(axis=0), full_matrices=False)
    projected = z @ vt[:k].T
    radius = threshold * scale
    if z.shape[0] <= BRUTE_FORCE_MAX:
        candidates = _pairs_within(projected, radius)
    else:
        from scipy.spatial import cKDTree  # here: importing scipy.spatial costs 0.3 s and 65 MB

        candidates = sorted(cKDTree(projected).query_pairs(radius))
    pairs = []
    for i, j in candidates:
        d = float(np.linalg.norm(z[i] - z[j]) / scale)
        if d < threshold:
            pairs.append((int(index[i]), int(index[j]), d))
    return pairs


def nearest_neighbour_distances(signatures: np.ndarray, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """Each episode's RMS distance to its nearest other episode, in standardised signature space.

    Exact (blocked distance matrices) up to BRUTE_FORCE_MAX episodes; beyond, a k-d tree on the 16
    leading principal components gives the neighbour, whose full distance is then reported.
    """
    out = np.full(np.shape(signatures)[0], np.nan)
    z, index, scale = _rms_space(signatures, points)
    if z.shape[0] < 2:
        return out
    if z.shape[0] <= BRUTE_FORCE_MAX:
        squared = np.einsum("ij,ij->i", z, z)
        nearest = np.empty(z.shape[0])
        step = _block_rows(z.shape[0])
        for start in range(0, z.shape[0], step):
            block = squared[start: start + step, None] + squared[None, :] - 2 * z[start: start + step] @ z.T
            block[np.arange(block.shape[0]), np.arange(start, start + block.shape[0])] = np.inf
            nearest[start: start + step] = np.sqrt(np.maximum(block.min(axis=1), 0))
    else:
        from scipy.spatial import cKDTree

        _, _, vt = np.linalg.svd(z - z.mean(axis=0), full_matrices=False)
        projected = z @ vt[:16].T
        _, neighbour = cKDTree(projected).query(projected, k=2)
        nearest = np.linalg.norm(z - z[neighbour[:, 1]], axis=1)
    out[index] = nearest / scale
    return out
