"""How much of the space an episode covers: histogram entropy and principal-component spread."""

import numpy as np

from calibra.metrics.kinematics import as_2d

ENTROPY_BINS = 32


def compute_action_entropy(x, low=None, high=None, bins: int = ENTROPY_BINS) -> float:
    """Shannon entropy in bits of a ``bins``-bin histogram per dimension over [low, high] (the
    dataset's range of that dimension; the episode's own when not given), averaged over dimensions.
    A dimension with no range has zero entropy. At most log2(bins) = 5 bits."""
    x = as_2d(x)
    if x.shape[0] == 0:
        return float("nan")
    low = np.nanmin(x, axis=0) if low is None else np.asarray(low, dtype=np.float64)
    high = np.nanmax(x, axis=0) if high is None else np.asarray(high, dtype=np.float64)
    bits = []
    for d in range(x.shape[1]):
        column = x[:, d][np.isfinite(x[:, d])]
        if column.size == 0 or not high[d] > low[d]:
            bits.append(0.0)
            continue
        counts, _ = np.histogram(column, bins=bins, range=(low[d], high[d]))
        p = counts[counts > 0] / counts.sum()
        bits.append(float(-(p * np.log2(p)).sum()))
    return float(np.mean(bits))


compute_state_entropy = compute_action_entropy


def compute_pca_top2_variance(x) -> float:
    """Share of the episode's variance (dimensions standardised) in its first two principal
    components: near 1 for a motion confined to a plane of joint space."""
    x = as_2d(x)
    x = x[np.all(np.isfinite(x), axis=1)]
    std = x.std(axis=0) if x.shape[0] else np.array([])
    x = x[:, std > 0]
    if x.shape[0] < 3 or x.shape[1] == 0:
        return float("nan")
    if x.shape[1] <= 2:
        return 1.0
    z = (x - x.mean(axis=0)) / x.std(axis=0)
    eigen = np.sort(np.linalg.eigvalsh(np.cov(z, rowvar=False)))[::-1]
    return float(eigen[:2].sum() / eigen.sum())


SIGNATURE_POINTS = 32


def compute_signature(x, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """The trajectory resampled to ``points`` evenly spaced instants of its own duration, flattened
    (points * D): a fixed-length behavioural fingerprint for comparing episodes."""
    x = as_2d(x)
    if x.shape[0] < 2 or not np.all(np.isfinite(x)):
        return np.full(points * x.shape[1], np.nan)
    src = np.linspace(0.0, 1.0, x.shape[0])
    dst = np.linspace(0.0, 1.0, points)
    return np.stack([np.interp(dst, src, x[:, d]) for d in range(x.shape[1])], axis=1).ravel()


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


def _rms_space(signatures, points):
    z = standardise_signatures(signatures, points)
    keep = np.flatnonzero(np.all(np.isfinite(z), axis=1))
    return z[keep], keep, np.sqrt(max(z.shape[1], 1))  # RMS distance = Euclidean / sqrt(columns)


def near_duplicate_pairs(signatures: np.ndarray, threshold: float,
                         points: int = SIGNATURE_POINTS) -> list[tuple[int, int, float]]:
    """Pairs (i, j, distance), i < j, of episodes whose standardised signatures differ by less
    than ``threshold`` RMS.

    Candidates come from a k-d tree on at most 16 principal components (projected distances never
    exceed true ones, so no pair is missed), then each is checked on the full vectors.
    """
    from scipy.spatial import cKDTree

    z, index, scale = _rms_space(signatures, points)
    if z.shape[0] < 2:
        return []
    k = min(16, z.shape[0], z.shape[1])
    _, _, vt = np.linalg.svd(z - z.mean(axis=0), full_matrices=False)
    projected = z @ vt[:k].T
    pairs = []
    for i, j in sorted(cKDTree(projected).query_pairs(threshold * scale)):
        d = float(np.linalg.norm(z[i] - z[j]) / scale)
        if d < threshold:
            pairs.append((int(index[i]), int(index[j]), d))
    return pairs


def nearest_neighbour_distances(signatures: np.ndarray, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """Each episode's RMS distance to its nearest other episode, in standardised signature space."""
    from scipy.spatial import cKDTree

    out = np.full(np.shape(signatures)[0], np.nan)
    z, index, scale = _rms_space(signatures, points)
    if z.shape[0] < 2:
        return out
    dist, _ = cKDTree(z).query(z, k=2)
    out[index] = dist[:, 1] / scale
    return out
