"""The selection strategies on small feature matrices with known answers."""

import numpy as np
import pytest

from calibra.coreset import strategies


@pytest.fixture
def clusters():
    rng = np.random.default_rng(0)
    centres = np.array([[0, 0], [10, 0], [0, 10], [10, 10]], dtype=float)
    X = np.vstack([c + rng.normal(0, 0.3, size=(25, 2)) for c in centres])
    return X, np.repeat(np.arange(4), 25)


def test_farthest_point_visits_every_cluster_first(clusters):
    X, label = clusters
    chosen = strategies.farthest_point(X, 4, start=0)
    assert len(set(chosen)) == 4 and set(label[chosen]) == {0, 1, 2, 3}


def test_plain_python_loop_chooses_the_same(clusters):
    X, _ = clusters
    assert strategies.greedy_python(X.tolist(), 12, start=3) == strategies.farthest_point(X, 12, start=3)


def test_kcenter_radius_is_within_twice_the_optimum(clusters):
    X, label = clusters
    chosen, radius = strategies.kcenter(X, 4, np.random.default_rng(1))
    # One centre per cluster, at its mean, is a feasible answer: the optimum is at most its radius.
    centres = np.array([X[label == c].mean(axis=0) for c in range(4)])
    feasible = np.sqrt(((X[:, None, :] - centres[None]) ** 2).sum(-1)).min(axis=1).max()
    assert radius <= 2 * feasible + 1e-9
    assert set(label[chosen]) == {0, 1, 2, 3}


def _naive_facility(X, k):
    S = strategies._similarities(X).toarray()
    best, chosen = np.zeros(len(X)), []
    for _ in range(k):
        gains = np.maximum(S - best[:, None], 0).sum(axis=0)
        gains[chosen] = -1
        j = int(np.argmax(gains))
        chosen.append(j)
        best = np.maximum(best, S[:, j])
    return chosen, best.sum()


def test_lazy_facility_location_equals_the_naive_greedy(clusters):
    X, _ = clusters
    lazy, objective = strategies.facility_location(X, 10)
    naive, naive_objective = _naive_facility(X, 10)
    assert objective == pytest.approx(naive_objective)
    assert objective == pytest.approx(strategies.facility_objective(X, lazy))
    random = list(np.random.default_rng(2).permutation(len(X))[:10])
    assert objective >= strategies.facility_objective(X, random)


def test_sparse_facility_location_beyond_the_dense_limit(monkeypatch, clusters):
    X, label = clusters
    monkeypatch.setattr(strategies, "DENSE_FACILITY_MAX", 10)
    chosen, objective = strategies.facility_location(X, 8)
    assert len(set(chosen)) == 8 and objective > 0 and set(label[chosen]) == {0, 1, 2, 3}


def test_herding_matches_the_mean_better_than_random(clusters):
    X, _ = clusters
    chosen = strategies.herding(X, 8)
    gap = np.linalg.norm(X[chosen].mean(axis=0) - X.mean(axis=0))
    rng = np.random.default_rng(3)
    random_gaps = [np.linalg.norm(X[rng.permutation(len(X))[:8]].mean(axis=0) - X.mean(axis=0)) for _ in range(50)]
    assert gap < np.median(random_gaps)
