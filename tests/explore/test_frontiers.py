import math
from dataclasses import replace

import numpy as np
import pytest

from sensemap_bench.explore.frontiers import find_clusters, frontier_mask, label_clusters
from sensemap_bench.explore.sensemap_explorer import eq7_terms
from tests.explore.reference import (
    cluster_summary_ref,
    clusters_ref,
    find_clusters_scipy,
    frontier_ref,
    same_clusters,
)


def random_map(rng, shape=(28, 33)):
    """A probability map with free blobs, obstacles and graded uncertainty."""
    prob = rng.uniform(0.1, 0.5, shape).astype(np.float32)
    prob[rng.random(shape) < 0.45] = 0.0
    prob[rng.random(shape) < 0.1] = 1.0
    free = prob < 0.1
    unknown = (prob >= 0.1) & (prob <= 0.5)
    return prob, free, unknown


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("seed", range(5))
def test_frontier_mask_matches_reference(seed, connectivity):
    _, free, unknown = random_map(np.random.default_rng(seed))
    np.testing.assert_array_equal(frontier_mask(free, unknown, connectivity), frontier_ref(free, unknown, connectivity))


@pytest.mark.parametrize("seed", range(5))
def test_labels_match_bfs_partition(seed):
    _, free, unknown = random_map(np.random.default_rng(10 + seed))
    mask = frontier_ref(free, unknown)
    labels, n = label_clusters(mask)
    ref = clusters_ref(mask)
    assert n == len(ref)
    got = {frozenset(map(tuple, np.argwhere(labels == k))) for k in range(1, n + 1)}
    assert got == {frozenset(c) for c in ref}


@pytest.mark.parametrize("seed", range(6))
def test_cluster_summary_matches_reference(seed):
    rng = np.random.default_rng(20 + seed)
    prob, free, unknown = random_map(rng)
    dist = np.where(free & (rng.random(free.shape) < 0.7), rng.uniform(0, 50, free.shape), np.inf)
    cl = find_clusters(prob, free, unknown, dist)
    ref = cluster_summary_ref(prob, free, unknown, dist)
    assert cl.n == len(ref)
    for i in range(cl.n):
        cells = frozenset(map(tuple, np.argwhere(cl.labels == cl.ids[i])))
        size, cen, target, d, unc = ref[cells]
        assert cl.size[i] == size
        np.testing.assert_allclose(cl.centroid[i], cen)
        assert tuple(cl.target[i]) == tuple(target)
        assert (math.isinf(d) and math.isinf(cl.dist[i])) or cl.dist[i] == pytest.approx(d)
        assert cl.uncertainty[i] == pytest.approx(unc, abs=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_scipy_reference_matches_ours_and_the_loop_reference(seed):
    """The benchmark's scipy.ndimage reference computes the same clusters and Eq. 7 choice as ours
    (and as the per-cell loops), and ``same_clusters`` notices a wrong target or centre."""
    rng = np.random.default_rng(40 + seed)
    prob, free, unknown = random_map(rng, (41, 37))
    dist = np.where(free & (rng.random(free.shape) < 0.7), rng.uniform(0, 50, free.shape), np.inf)
    cl = find_clusters(prob, free, unknown, dist)
    ref = find_clusters_scipy(prob, free, unknown, dist, 10.0, 1.0, 0.0625)
    assert cl.n > 3 and same_clusters(cl, ref) is None
    a, b = eq7_terms(cl.uncertainty, 10.0, 1.0, 0.0625)
    np.testing.assert_array_equal(cl.target[np.argmin(a + b * cl.dist)], ref["chosen"])
    loop = cluster_summary_ref(prob, free, unknown, dist)
    assert sorted(v[0] for v in loop.values()) == sorted(ref["size"].tolist())
    moved = cl.target.copy()
    moved[0] = moved[0] + 1 if moved[0, 0] >= 0 else (0, 0)
    assert same_clusters(replace(cl, target=moved), ref) == "cluster target differ"
    assert same_clusters(replace(cl, centroid=cl.centroid + 1e-6), ref) == "cluster centroid differ"


def test_min_size_drops_small_clusters_and_cost():
    obs = np.full((20, 20), 0.5, np.float32)
    obs[2:12, 2:12] = 0.0  # a room whose whole border is frontier
    obs[17, 17] = 0.0  # a single free speck
    free, unknown = obs == 0.0, obs == 0.5
    cl = find_clusters(obs, free, unknown, None, min_size=2)
    assert cl.n == 1 and cl.size[0] == 36
    assert cl.uncertainty[0] == 0.0  # plain observation: unknown is exactly 0.5
    a, b = eq7_terms(cl.uncertainty, 2.0, 1.0, 0.05)
    assert a[0] + b * cl.dist[0] == 0.0
    assert free[tuple(cl.target[0])]


def test_unreachable_cluster_has_no_target():
    obs = np.full((10, 10), 0.5, np.float32)
    obs[4:6, 4:6] = 0.0
    free, unknown = obs == 0.0, obs == 0.5
    cl = find_clusters(obs, free, unknown, np.full(obs.shape, np.inf))
    assert cl.n == 1 and not cl.reachable[0] and (cl.target[0] == -1).all()
    a, b = eq7_terms(cl.uncertainty, 1.0, 1.0, 0.05)
    assert math.isinf(a[0] + b * cl.dist[0])


def test_shape_mismatch_raises():
    with pytest.raises(ValueError, match="equal 2-D shapes"):
        frontier_mask(np.ones((3, 3), bool), np.ones((3, 4), bool))
