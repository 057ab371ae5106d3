"""Selection strategies over a feature matrix X (N episodes x F): each returns the chosen rows in
the order chosen. They are written once, vectorised with numpy; ``greedy_python`` is the plain
loop the benchmark compares against."""

from __future__ import annotations

from calibra.lazy import np

FACILITY_NEIGHBOURS = 20  # nonzero similarities per episode in the sparse facility-location graph
# The neighbours are approximate beyond DENSE_FACILITY_MAX: each is within (1 + KNN_EPS) times the
# true k-th neighbour's distance (an exact 16-D k-d tree query on 50,000 episodes takes 20x longer).
KNN_EPS = 1.0
DENSE_FACILITY_MAX = 1000  # up to this many episodes facility location uses every similarity


def _squared_norms(X: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", X, X)


def _farthest(X: np.ndarray, k: int, start: int, weights: np.ndarray | None = None):
    """Farthest-point selection and each episode's squared distance to the chosen set."""
    n = X.shape[0]
    norms = _squared_norms(X)
    nearest = np.full(n, np.inf)
    chosen = [int(start)] if min(k, n) > 0 else []
    while chosen:
        c = chosen[-1]
        np.minimum(nearest, norms + norms[c] - 2.0 * (X @ X[c]), out=nearest)
        nearest[chosen[-1]] = -np.inf
        if len(chosen) == min(k, n):
            break
        score = nearest if weights is None else np.where(np.isfinite(nearest), nearest * weights, nearest)
        nxt = int(np.argmax(score))
        if not np.isfinite(nearest[nxt]):
            break
        chosen.append(nxt)
    return chosen, nearest


def farthest_point(X: np.ndarray, k: int, start: int, weights: np.ndarray | None = None) -> list[int]:
    """Greedy farthest-point (max coverage): each step takes the episode farthest from everything
    chosen so far, its distance scaled by ``weights`` (quality, entropy) when given. O(N·K·F)."""
    return _farthest(X, k, start, weights)[0]


def kcenter(X: np.ndarray, k: int, rng: np.random.Generator) -> tuple[list[int], float]:
    """Gonzalez's K-center greedy from a random start: within 2x of the optimal covering radius.
    Returns the choice and its covering radius (the largest distance of any episode to the set)."""
    chosen, nearest = _farthest(X, k, int(rng.integers(X.shape[0])))
    covered = nearest[np.isfinite(nearest)]
    return chosen, float(np.sqrt(max(covered.max(), 0.0))) if covered.size else 0.0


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
    dist, idx = cKDTree(X).query(X, k=kk, eps=KNN_EPS, workers=-1)
    scale = max(float(dist.max()), 1e-12)
    rows = np.repeat(np.arange(n), kk)
    sims = np.maximum(1.0 - dist.ravel() / scale, 0.0)
    # s[i, j]: how well episode j represents episode i; columns are candidates.
    return sparse.csc_matrix((sims, (rows, idx.ravel())), shape=(n, n))


def facility_location(X: np.ndarray, k: int) -> tuple[list[int], float]:
    """Greedy facility location: maximise sum_i max_{j in S} s(i, j) (Nemhauser et al. 1978).

    Every candidate's gain is kept exact and updated when a choice raises how well some episodes
    are represented: only the columns that share those episodes change (the sparse graph's rows),
    so each step costs the neighbourhood, not N. Returns the choice and its objective value.
    """
    S = _similarities(X)
    rows_of = S.tocsr()  # rows: for an episode i, the candidates j with s(i, j) > 0
    n = X.shape[0]
    k = min(k, n)
    best = np.zeros(n)  # how well each episode is represented so far
    gains = np.asarray(S.sum(axis=0)).ravel()
    chosen, objective = [], 0.0
    for _ in range(k):
        j = int(np.argmax(gains))
        if not np.isfinite(gains[j]):
            break
        objective += float(gains[j])
        chosen.append(j)
        gains[j] = -np.inf
        rows = S.indices[S.indptr[j]:S.indptr[j + 1]]
        new = S.data[S.indptr[j]:S.indptr[j + 1]]
        old = best[rows]
        up = new > old
        rows, old, new = rows[up], old[up], new[up]
        if not rows.size:
            continue
        best[rows] = new
        starts, ends = rows_of.indptr[rows], rows_of.indptr[rows + 1]
        lengths = ends - starts
        at = np.repeat(starts - np.r_[0, np.cumsum(lengths)[:-1]], lengths) + np.arange(lengths.sum())
        cols, sims = rows_of.indices[at], rows_of.data[at]
        o, w = np.repeat(old, lengths), np.repeat(new, lengths)
        # A candidate's gain from episode i falls from (s - old)+ to (s - new)+.
        delta = np.maximum(sims - o, 0.0) - np.maximum(sims - w, 0.0)
        np.subtract.at(gains, cols, delta)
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
