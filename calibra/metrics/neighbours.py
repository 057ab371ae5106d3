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


BRUTE_FORCE_MAX = 20000  # near-duplicate candidates: blocked distances up to here, a k-d tree beyond
# Distances per block (8 MB, two blocks alive at once): the memory does not grow with the
# episodes; 32 MB blocks set the audit's peak memory.
BLOCK_VALUES = 1_000_000
# The nearest-neighbour screen's float32 blocks (16 MB): at 20,000 episodes 4.5 s against 5.9 s
# with BLOCK_VALUES, whose thin blocks read the whole matrix once per 50 rows.
SCREEN_BLOCK_VALUES = 4_000_000


def _block_rows(n: int, values: int = BLOCK_VALUES) -> int:
    return max(1, values // max(n, 1))


def _squared_distances(x: np.ndarray, squared: np.ndarray, start: int, rows: int) -> np.ndarray:
    """|x_i - x_j|^2 for rows i of the block from ``start`` and every row j, by the expansion
    |x_i|^2 + |x_j|^2 - 2 x_i.x_j, subtracting in place (one block of temporaries, not three)."""
    block = squared[start: start + rows, None] + squared[None, :]
    block -= 2 * x[start: start + rows] @ x.T
    return block


def _pairs_within(x: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, of rows of ``x`` no farther apart than ``radius`` (a hair more, never
    less: the squared-norm expansion rounds; candidates are checked exactly afterwards)."""
    squared = np.einsum("ij,ij->i", x, x)
    limit = radius * radius * (1 + 1e-9) + 1e-12
    out = []
    rows_per_block = _block_rows(x.shape[0])
    for start in range(0, x.shape[0], rows_per_block):
        block = _squared_distances(x, squared, start, rows_per_block)
        rows, cols = np.nonzero(block <= limit)
        rows = rows + start
        keep = cols > rows
        out += list(zip(rows[keep].tolist(), cols[keep].tolist(), strict=True))
    return sorted(out)


def _rms_space(signatures, points):
    z = standardise_signatures(signatures, points)
    keep = np.flatnonzero(np.all(np.isfinite(z), axis=1))
    kept = z if keep.size == z.shape[0] else z[keep]  # no copy in the usual case
    return kept, keep, np.sqrt(max(z.shape[1], 1))  # RMS distance = Euclidean / sqrt(columns)


def near_duplicate_pairs(signatures: np.ndarray, threshold: float,
                         points: int = SIGNATURE_POINTS) -> list[tuple[int, int, float]]:
    """Pairs (i, j, distance), i < j, of episodes whose standardised signatures differ by less
    than ``threshold`` RMS.

    Candidates are the pairs within the threshold on at most 16 principal components (projected
    distances never exceed true ones, so no pair is missed), found by blocked distance matrices up
    to BRUTE_FORCE_MAX episodes and by a k-d tree beyond; each is then checked on the full vectors.
    """
    return _near_duplicates(_rms_space(signatures, points), threshold)


def pairs_and_nearest(signatures: np.ndarray, threshold: float, points: int = SIGNATURE_POINTS):
    """near_duplicate_pairs, and each episode's nearest-neighbour distance (_nearest), with the
    signatures standardised once for both."""
    space = _rms_space(signatures, points)
    return _near_duplicates(space, threshold), _nearest(space, np.shape(signatures)[0])


def _leading_axes(z: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` principal axes of the rows of ``z``, (k, width), from the eigenvectors of their
    covariance (width x width): an SVD of the centred rows held three copies of them (650 MB at
    20,000 episodes). Fewer rows than columns (a small dataset, 448-value signatures): the SVD of
    the rows is the cheaper of the two (the eigen decomposition took 0.1 s of a 12-episode audit's
    0.5). Any orthonormal axes keep projected distances within the true ones, which is all the
    candidate search needs: the pairs found and their distances do not depend on the choice."""
    mean = z.mean(axis=0)
    if z.shape[0] < z.shape[1]:
        return np.linalg.svd(z - mean, full_matrices=False)[2][:k]
    covariance = z.T @ z / z.shape[0] - np.outer(mean, mean)
    _, vectors = np.linalg.eigh(covariance)
    return vectors[:, ::-1][:, :k].T


def _near_duplicates(space, threshold: float) -> list[tuple[int, int, float]]:
    z, index, scale = space
    if z.shape[0] < 2:
        return []
    projected = z @ _leading_axes(z, min(16, z.shape[0], z.shape[1])).T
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


def _nearest(space, n: int) -> np.ndarray:
    """Each of the ``n`` episodes' RMS distance to its nearest other episode, in standardised
    signature space (NaN where its signature is not finite): exact at any size.

    The distance matrix is screened a block of rows at a time in float32 (half the time of float64
    products: the step is quadratic in the episodes, 9 s of a 10 M-frame audit), which keeps, for
    each episode, every other one that could be its nearest within the rounding of that screen
    (_screen_slack); those few distances are then taken exactly in float64. A k-d tree on principal
    components, used here beyond 20,000 episodes before, gave the wrong neighbour for 87% of the
    episodes of a 20,000-episode dataset (the leading 16 components of 448 hold too little of the
    spread): its trajectory_diversity read 0.998 where the exact value is 0.833.
    """
    out = np.full(n, np.nan)
    z, index, scale = space
    if z.shape[0] < 2:
        return out
    x = z.astype(np.float32)
    squared = np.einsum("ij,ij->i", x, x)
    slack = _screen_slack(z.shape[1]) * squared.astype(np.float64)
    nearest = np.empty(z.shape[0])
    step = _block_rows(z.shape[0], SCREEN_BLOCK_VALUES)
    for start in range(0, z.shape[0], step):
        block = _squared_distances(x, squared, start, step)
        rows = np.arange(block.shape[0])
        block[rows, start + rows] = np.inf
        closest = block.argmin(axis=1)
        # An episode j can be the nearest only if its screened distance is within both
        # roundings of the screened minimum: d~_ij - e_ij <= d~_ik + e_ik + e_ij (k: the minimum).
        limit = block[rows, closest] + slack[closest] + 2 * slack[start + rows]
        with np.errstate(invalid="ignore"):
            candidate = (block - slack[None, :]) <= limit[:, None]
        r, c = np.nonzero(candidate)
        r += start
        exact = np.einsum("ij,ij->i", z[r] - z[c], z[r] - z[c])
        best = np.full(block.shape[0], np.inf)
        np.minimum.at(best, r - start, exact)
        nearest[start: start + step] = np.sqrt(best)
    out[index] = nearest / scale
    return out


def _screen_slack(width: int) -> float:
    """A bound, per unit of |a|^2 + |b|^2, on how far a squared distance taken in float32 by the
    expansion |a|^2 + |b|^2 - 2 a.b strays from the float64 one: the dot products' rounding over
    ``width`` terms (Higham's gamma_n), the values' own rounding to float32 (4u), doubled for
    the norms that scale it being float32 too."""
    u = float(np.finfo(np.float32).eps) / 2
    terms = (width + 10) * u
    return 2 * terms / (1 - terms)
