"""Selection strategies over a feature matrix X (N episodes x F): each returns the chosen rows in
the order chosen. They are written once, vectorised with numpy; ``greedy_python`` is the plain
loop the benchmark compares against."""

import heapq

import numpy as np

FACILITY_NEIGHBOURS = 20  # nonzero similarities per episode in the sparse facility-location graph
DENSE_FACILITY_MAX = 3000  # up to this many episodes facility location uses every similarity


def _squared_norms(X: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", X, X)


def farthest_point(X: np.ndarray, k: int, start: int, weights: np.ndarray | None = None) -> list[int]:
    """Greedy farthest-point (max coverage): each step takes the episode farthest from everything
    chosen so far, its distance scaled by ``weights`` (quality, entropy) when given. O(N·K·F)."""
    n = X.shape[0]
    k = min(k, n)
    if k <= 0:
        return []
    norms = _squared_norms(X)
    nearest = np.full(n, np.inf)
    chosen = [int(start)]
    for _ in range(k - 1):
        c = chosen[-1]
        d = norms + norms[c] - 2.0 * (X @ X[c])
        np.minimum(nearest, d, out=nearest)
        nearest[c] = -np.inf
        score = nearest if weights is None else np.where(np.isfinite(nearest), nearest * weights, nearest)
        nxt = int(np.argmax(score))
        if not np.isfinite(nearest[nxt]):
            break
        chosen.append(nxt)
    return chosen


def kcenter(X: np.ndarray, k: int, rng: np.random.Generator) -> tuple[list[int], float]:
    """Gonzalez's K-center greedy from a random start: within 2x of the optimal covering radius.
    Returns the choice and its covering radius (the largest distance of any episode to the set)."""
    chosen = farthest_point(X, k, int(rng.integers(X.shape[0])))
    norms = _squared_norms(X)
    nearest = np.full(X.shape[0], np.inf)
    for start in range(0, len(chosen), 512):
        block = X[chosen[start:start + 512]]
        d = norms[:, None] + _squared_norms(block)[None, :] - 2.0 * X @ block.T
        np.minimum(nearest, d.min(axis=1), out=nearest)
    return chosen, float(np.sqrt(max(nearest.max(), 0.0))) if len(chosen) else 0.0


def herding(X: np.ndarray, k: int) -> list[int]:
    """Kernel herding with a linear kernel: each step takes the episode that brings the running
    mean of the chosen set closest to the mean of all episodes (Welling 2009; Chen et al. 2010)."""
    n = X.shape[0]
    k = min(k, n)
    mu = X.mean(axis=0)
    w = mu.copy()
    taken = np.zeros(n, dtype=bool)
    chosen = []
    for _ in range(k):
        score = X @ w
        score[taken] = -np.inf
        i = int(np.argmax(score))
        chosen.append(i)
        taken[i] = True
        w += mu - X[i]
    return chosen


def _similarities(X: np.ndarray):
    """Sparse similarity (CSC, N x N): each episode to its nearest neighbours, 1 at distance 0
    falling linearly to 0 at the largest neighbour distance; dense below DENSE_FACILITY_MAX."""
    from scipy import sparse
    from scipy.spatial import cKDTree

    n = X.shape[0]
    if n <= DENSE_FACILITY_MAX:
        norms = _squared_norms(X)
        d = np.sqrt(np.maximum(norms[:, None] + norms[None, :] - 2.0 * X @ X.T, 0.0))
        return sparse.csc_matrix(np.maximum(1.0 - d / max(d.max(), 1e-12), 0.0))
    kk = min(FACILITY_NEIGHBOURS, n)
    dist, idx = cKDTree(X).query(X, k=kk)
    scale = max(float(dist.max()), 1e-12)
    rows = np.repeat(np.arange(n), kk)
    sims = np.maximum(1.0 - dist.ravel() / scale, 0.0)
    # s[i, j]: how well episode j represents episode i; columns are candidates.
    return sparse.csc_matrix((sims, (rows, idx.ravel())), shape=(n, n))


def facility_location(X: np.ndarray, k: int) -> tuple[list[int], float]:
    """Lazy greedy facility location: maximise sum_i max_{j in S} s(i, j) (Nemhauser et al. 1978;
    lazy evaluations, Minoux 1978). Returns the choice and its objective value."""
    S = _similarities(X)
    n = X.shape[0]
    k = min(k, n)
    best = np.zeros(n)  # how well each episode is represented so far
    indptr, indices, data = S.indptr, S.indices, S.data

    def gain(j: int) -> float:
        rows = indices[indptr[j]:indptr[j + 1]]
        return float(np.maximum(data[indptr[j]:indptr[j + 1]] - best[rows], 0.0).sum())

    heap = [(-gain(j), j) for j in range(n)]
    heapq.heapify(heap)
    chosen, objective = [], 0.0
    while heap and len(chosen) < k:
        neg, j = heapq.heappop(heap)
        fresh = gain(j)
        if heap and fresh < -heap[0][0] - 1e-12:  # stale: someone else may now be better
            heapq.heappush(heap, (-fresh, j))
            continue
        rows = indices[indptr[j]:indptr[j + 1]]
        np.maximum.at(best, rows, data[indptr[j]:indptr[j + 1]])
        objective += fresh
        chosen.append(j)
    return chosen, objective


def facility_objective(X: np.ndarray, chosen: list[int]) -> float:
    """The facility-location objective of any choice, on the same similarity graph."""
    S = _similarities(X)
    if not chosen:
        return 0.0
    return float(S[:, chosen].max(axis=1).toarray().sum())


def greedy_python(X: list[list[float]], k: int, start: int) -> list[int]:
    """Farthest-point in plain Python loops: the baseline the benchmark measures numpy against."""
    n = len(X)
    nearest = [float("inf")] * n
    chosen = [start]
    for _ in range(min(k, n) - 1):
        c = X[chosen[-1]]
        for i in range(n):
            d = 0.0
            for a, b in zip(X[i], c, strict=True):
                d += (a - b) * (a - b)
            if d < nearest[i]:
                nearest[i] = d
        for i in chosen:
            nearest[i] = -1.0
        chosen.append(max(range(n), key=nearest.__getitem__))
    return chosen
