"""How much of the space an episode covers: histogram entropy and principal-component spread."""

import numpy as np

from calibra.metrics import segments as sg
from calibra.metrics.kinematics import as_2d
from calibra.metrics.segments import Batch

ENTROPY_BINS = 32


def entropy_batch(b: Batch, low, high, bins: int = ENTROPY_BINS) -> np.ndarray:
    """Per episode: mean over dimensions of the Shannon entropy (bits) of a ``bins``-bin histogram
    over [low, high] of that dimension. One bincount over (episode, dimension, bin) for all."""
    x, seg, n = b.x, b.seg, b.n
    dims = x.shape[1]
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    span = np.where(high > low, high - low, 1.0)
    with np.errstate(invalid="ignore"):
        index = np.floor((x - low) / span * bins)
        inside = np.isfinite(x) & (x >= low) & (x <= high)
    index = np.clip(np.nan_to_num(index), 0, bins - 1).astype(np.int64)  # the top edge joins the last bin
    key = (seg[:, None] * dims + np.arange(dims)) * bins + index
    hist = np.bincount(key[inside], minlength=n * dims * bins).reshape(n, dims, bins).astype(np.float64)
    totals = hist.sum(axis=2, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = hist / totals
        bits = -np.sum(np.where(p > 0, p * np.log2(np.where(p > 0, p, 1.0)), 0.0), axis=2)
    bits[:, ~(high > low)] = 0.0  # a dimension without range has no entropy
    bits[totals[:, :, 0] == 0] = 0.0
    out = bits.mean(axis=1) if dims else np.full(n, np.nan)
    out[sg.counts(seg, n) == 0] = np.nan
    return out


def compute_action_entropy(x, low=None, high=None, bins: int = ENTROPY_BINS) -> float:
    """Shannon entropy in bits of a ``bins``-bin histogram per dimension over [low, high] (the
    dataset's range of that dimension; the episode's own when not given), averaged over dimensions.
    A dimension with no range has zero entropy. At most log2(bins) = 5 bits."""
    x = as_2d(x)
    if x.shape[0] == 0:
        return float("nan")
    low = np.nanmin(x, axis=0) if low is None else low
    high = np.nanmax(x, axis=0) if high is None else high
    return float(entropy_batch(Batch.one(x), low, high, bins)[0])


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


def pca_top2_variance_batch(b: Batch) -> np.ndarray:
    """compute_pca_top2_variance per episode: the standardised covariance matrices of all
    episodes stacked, and one batched eigen-decomposition."""
    x, seg, n = b.x, b.seg, b.n
    c = sg.counts(seg, n)
    finite_rows = np.all(np.isfinite(x), axis=1)
    x, seg = sg.rows(x, finite_rows), seg[finite_rows]
    c = sg.counts(seg, n)
    mean = sg.mean(x, seg, n)
    centred = x - mean[seg]
    std = np.sqrt(sg.mean(centred**2, seg, n))  # population std, as compute_pca_top2_variance
    live = std > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(live[seg], centred / std[seg], 0.0)
    bounds = np.r_[0, np.cumsum(c)]
    cov = np.stack([z[i:j].T @ z[i:j] for i, j in zip(bounds[:-1], bounds[1:], strict=True)]) \
        if n else np.empty((0, x.shape[1], x.shape[1]))
    eigen = np.sort(np.linalg.eigvalsh(cov), axis=1)[:, ::-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = eigen[:, :2].sum(axis=1) / eigen.sum(axis=1)
    k = live.sum(axis=1)
    out[k <= 2] = 1.0
    out[(c < 3) | (k == 0)] = np.nan
    return out


SIGNATURE_POINTS = 32


def signature_batch(b: Batch, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """Per episode: the trajectory linearly interpolated at ``points`` evenly spaced instants of
    its own frame range, flattened point-major ((points * D,) per row of the result)."""
    x, seg, n = b.x, b.seg, b.n
    c = sg.counts(seg, n)
    starts = np.r_[0, np.cumsum(c)[:-1]]
    pos = np.linspace(0.0, 1.0, points)[None, :] * np.maximum(c - 1, 0)[:, None]  # (n, points)
    low = np.floor(pos).astype(np.int64)
    high = np.minimum(low + 1, np.maximum(c - 1, 0)[:, None])
    frac = (pos - low)[:, :, None]
    first, second = starts[:, None] + low, starts[:, None] + high
    if x.shape[0] == 0:
        return np.full((n, points * x.shape[1]), np.nan)
    first, second = np.clip(first, 0, x.shape[0] - 1), np.clip(second, 0, x.shape[0] - 1)
    out = (x[first] * (1 - frac) + x[second] * frac).reshape(n, -1)
    finite = sg.reduce(np.minimum, np.all(np.isfinite(x), axis=1).astype(float), seg, n, 1.0) > 0
    out[(c < 2) | ~finite] = np.nan
    return out


def compute_signature(x, points: int = SIGNATURE_POINTS) -> np.ndarray:
    """The trajectory resampled to ``points`` evenly spaced instants of its own duration, flattened
    (points * D): a fixed-length behavioural fingerprint for comparing episodes."""
    return signature_batch(Batch.one(x), points)[0]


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


BRUTE_FORCE_MAX = 20000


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
        for start in range(0, z.shape[0], 1024):
            block = squared[start: start + 1024, None] + squared[None, :] - 2 * z[start: start + 1024] @ z.T
            block[np.arange(block.shape[0]), np.arange(start, start + block.shape[0])] = np.inf
            nearest[start: start + 1024] = np.sqrt(np.maximum(block.min(axis=1), 0))
    else:
        from scipy.spatial import cKDTree

        _, _, vt = np.linalg.svd(z - z.mean(axis=0), full_matrices=False)
        projected = z @ vt[:16].T
        _, neighbour = cKDTree(projected).query(projected, k=2)
        nearest = np.linalg.norm(z - z[neighbour[:, 1]], axis=1)
    out[index] = nearest / scale
    return out
