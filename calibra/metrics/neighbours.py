"""Distances between episodes in the standardised space of the ``action_signature`` feature:
near-duplicate pairs and each episode's nearest neighbour (the engine's pairs step)."""

from __future__ import annotations

from calibra.lazy import np

SIGNATURE_POINTS = 32  # instants per episode in action_signature


def standardise_signatures(signatures, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """Signatures (N, points * D) with each action dimension centred and scaled by its standard
    deviation over all episodes and instants. Per dimension, not per element: an element where
    every episode agrees (a gripper at rest at t=0) would otherwise blow noise up to a difference."""
    z = np.asarray(signatures)
    if z.dtype != np.float32:
        z = z.astype(np.float64, copy=False)
    n, width = z.shape
    cube = z.reshape(n, points, width // points) if width else z.reshape(n, 0, 0)
    finite = np.all(np.isfinite(z), axis=1)
    if finite.sum() == 0:
        return z.astype(np.float64, copy=False)
    usable = cube if finite.all() else cube[finite]  # no copy in the usual case
    mean = usable.mean(axis=(0, 1), dtype=np.float64)
    std = usable.std(axis=(0, 1), dtype=np.float64)
    out = cube - mean  # float64, float32 signatures too: the one copy standardising makes
    out /= np.where(std > 0, std, 1.0)
    return out.reshape(n, width)


# Distances per block of the screen (float32, 16 MB; a few such temporaries alive at once): the
# memory does not grow with the episodes. At 20,000 episodes 4.5 s, against 5.9 s with blocks a
# quarter the size, whose thin blocks read the whole matrix once per 50 rows.
BLOCK_VALUES = 4_000_000


def _rms_space(signatures, points):
    z = standardise_signatures(signatures, points)
    keep = np.flatnonzero(np.all(np.isfinite(z), axis=1))
    kept = z if keep.size == z.shape[0] else z[keep]  # no copy in the usual case
    return kept, keep, np.sqrt(max(z.shape[1], 1))  # RMS distance = Euclidean / sqrt(columns)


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
    rounding of that screen (_screen_slack); those few distances are then taken exactly in float64.
    (A k-d tree on 16 principal components, used beyond 20,000 episodes before, gave the wrong
    neighbour for most episodes of a 20,000-episode set: 16 components of 448 hold too little of
    the spread.)
    """
    z, index, scale = _rms_space(signatures, points)
    nearest = np.full(np.shape(signatures)[0], np.nan)
    if z.shape[0] < 2:
        return [], nearest
    x = z.astype(np.float32)
    squared = np.einsum("ij,ij->i", x, x)
    slack = (_screen_slack(z.shape[1]) * squared.astype(np.float64)).astype(np.float32)
    radius = np.float32((threshold * scale) ** 2)
    pairs: list[tuple[int, int, float]] = []
    found = np.empty(z.shape[0])
    step = max(1, BLOCK_VALUES // z.shape[0])
    for start in range(0, z.shape[0], step):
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
        for i, j in zip((r[duplicate] + start).tolist(), c[duplicate].tolist(), strict=True):
            d = float(np.linalg.norm(z[i] - z[j]) / scale)
            if d < threshold:
                pairs.append((int(index[i]), int(index[j]), d))
        near = value <= near_limit[r]
        r, c = r[near], c[near]
        exact = np.einsum("ij,ij->i", z[r + start] - z[c], z[r + start] - z[c])
        best = np.full(block.shape[0], np.inf)
        np.minimum.at(best, r, exact)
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
