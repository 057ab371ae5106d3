"""Distances between episodes in the standardised space of the ``action_signature`` feature:
near-duplicate pairs and each episode's nearest neighbour (the engine's pairs step)."""

from __future__ import annotations

from calibra.lazy import np

SIGNATURE_POINTS = 32  # instants per episode in action_signature


def _as_signatures(signatures) -> np.ndarray:
    z = np.asarray(signatures)
    return z if z.dtype == np.float32 else z.astype(np.float64, copy=False)


def _dimension_moments(z: np.ndarray, points: int):
    """Each action dimension's mean and standard deviation over every finite signature's
    instants; None where no signature is finite."""
    n, width = z.shape
    cube = z.reshape(n, points, width // points) if width else z.reshape(n, 0, 0)
    finite = np.all(np.isfinite(z), axis=1)
    if finite.sum() == 0:
        return None
    usable = cube if finite.all() else cube[finite]  # no copy in the usual case
    return usable.mean(axis=(0, 1), dtype=np.float64), usable.std(axis=(0, 1), dtype=np.float64)


def _standardised(z: np.ndarray, moments, points: int) -> np.ndarray:
    """Rows of ``z`` centred and scaled per dimension, float64 (float32 signatures too)."""
    n, width = z.shape
    cube = z.reshape(n, points, width // points) if width else z.reshape(n, 0, 0)
    mean, std = moments
    out = cube - mean
    out /= np.where(std > 0, std, 1.0)
    return out.reshape(n, width)


def standardise_signatures(signatures, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """Signatures (N, points * D) with each action dimension centred and scaled by its standard
    deviation over all episodes and instants. Per dimension, not per element: an element where
    every episode agrees (a gripper at rest at t=0) would otherwise blow noise up to a difference."""
    z = _as_signatures(signatures)
    moments = _dimension_moments(z, points)
    return z.astype(np.float64, copy=False) if moments is None else _standardised(z, moments, points)


# Distances per block of the screen (float32, 8 MB; a few such temporaries alive at once): the
# memory does not grow with the episodes. At 20,000 episodes 4.9 s, against 5.9 s with blocks
# half the size, whose thin blocks read the whole matrix once per 50 rows.
BLOCK_VALUES = 2_000_000
ROWS_PER_COPY = 4096  # signatures standardised at a time into the float32 screen (14 MB of float64)


def near_duplicate_pairs(signatures: np.ndarray, threshold: float,
                         points: int = SIGNATURE_POINTS) -> list[tuple[int, int, float]]:
    """Pairs (i, j, distance), i < j, of episodes whose standardised signatures differ by less
    than ``threshold`` RMS (see pairs_and_nearest)."""
    return pairs_and_nearest(signatures, threshold, points)[0]


def pairs_and_nearest(signatures: np.ndarray, threshold: float, points: int = SIGNATURE_POINTS):
    """Near-duplicate pairs (i, j, RMS distance), i < j, of episodes whose standardised signatures
    differ by less than ``threshold`` RMS, and each episode's RMS distance to its nearest other
    episode (NaN where its signature is not finite): both exact, at any size.

    One screen of the distance matrix, a block of rows at a time in float32 (half the time of
    float64 products: the step is quadratic in the episodes), keeps every pair that could be a
    near-duplicate and, for each episode, every other one that could be its nearest, within the
    rounding of that screen (_screen_slack); those few distances are then taken exactly, on the
    float64 standardised rows, made again for just those rows (a float64 copy of every signature
    held 72 MB at 20,000 episodes). (A k-d tree on 16 principal components, used beyond 20,000
    episodes before, gave the wrong neighbour for most episodes of a 20,000-episode set: 16
    components of 448 hold too little of the spread.)
    """
    signatures = _as_signatures(signatures)
    nearest = np.full(signatures.shape[0], np.nan)
    index = np.flatnonzero(np.all(np.isfinite(signatures), axis=1))
    if index.size < 2:
        return [], nearest
    kept = signatures if index.size == signatures.shape[0] else signatures[index]  # no copy in the usual case
    moments = _dimension_moments(kept, points)
    scale = np.sqrt(max(kept.shape[1], 1))  # RMS distance = Euclidean / sqrt(columns)

    def exact(rows: np.ndarray) -> np.ndarray:
        return _standardised(kept[rows], moments, points)

    x = np.empty(kept.shape, dtype=np.float32)
    for start in range(0, kept.shape[0], ROWS_PER_COPY):
        x[start: start + ROWS_PER_COPY] = exact(np.arange(start, min(start + ROWS_PER_COPY, kept.shape[0])))
    squared = np.einsum("ij,ij->i", x, x)
    slack = (_screen_slack(kept.shape[1]) * squared.astype(np.float64)).astype(np.float32)
    radius = np.float32((threshold * scale) ** 2)
    pairs: list[tuple[int, int, float]] = []
    found = np.empty(kept.shape[0])
    step = max(1, BLOCK_VALUES // kept.shape[0])
    for start in range(0, kept.shape[0], step):
        block = squared[start: start + step, None] + squared[None, :]
        block -= 2 * x[start: start + step] @ x.T
        rows = np.arange(block.shape[0])
        block[rows, start + rows] = np.inf
        block -= slack[None, :]  # each screened distance less the rounding its j side may add
        own = slack[start + rows]
        # With b_ij = d~_ij - slack_j, the screened distance less its j side's rounding bound
        # (e_ij = slack_i + slack_j): a near-duplicate, D_ij < r^2, has b_ij < r^2 + slack_i; the
        # nearest can only be a j with d~_ij - e_ij <= d~_ik + e_ik for the row's smallest b_ik,
        # that is b_ij <= b_ik + 2 slack_k + 2 slack_i (k's true distance is at most d~_ik + e_ik).
        closest = block.argmin(axis=1)
        pair_limit = radius + own
        near_limit = block[rows, closest] + 2 * slack[closest] + 2 * own
        r, c = np.nonzero(block <= np.maximum(pair_limit, near_limit)[:, None])
        value = block[r, c]
        duplicate = (value <= pair_limit[r]) & (c > r + start)
        if duplicate.any():
            i_rows, j_rows = r[duplicate] + start, c[duplicate]
            ids = np.unique(np.r_[i_rows, j_rows])
            z = dict(zip(ids.tolist(), exact(ids), strict=True))
            for i, j in zip(i_rows.tolist(), j_rows.tolist(), strict=True):
                d = float(np.linalg.norm(z[i] - z[j]) / scale)
                if d < threshold:
                    pairs.append((int(index[i]), int(index[j]), d))
        near = value <= near_limit[r]
        r, c = r[near], c[near]
        difference = exact(r + start) - exact(c)
        best = np.full(block.shape[0], np.inf)
        np.minimum.at(best, r, np.einsum("ij,ij->i", difference, difference))
        found[start: start + step] = np.sqrt(best)
    nearest[index] = found / scale
    return pairs, nearest


def _screen_slack(width: int) -> float:
    """A bound, per unit of |a|^2 + |b|^2, on how far a squared distance taken in float32 by the
    expansion |a|^2 + |b|^2 - 2 a.b strays from the float64 one: the dot products' rounding over
    ``width`` terms (Higham's gamma_n), the values' own rounding to float32 (4u) and the screen's
    few float32 sums after it, doubled for the norms that scale the bound being float32 too."""
    u = float(np.finfo(np.float32).eps) / 2
    terms = (width + 20) * u
    return 2 * terms / (1 - terms)
