"""Slow, obviously-correct references for the exploration kernels (tests and benchmark only)."""

from __future__ import annotations

import heapq
import math
from collections import deque

import numpy as np

SQRT2 = math.sqrt(2.0)
MOVES = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
         (-1, -1, SQRT2), (-1, 1, SQRT2), (1, -1, SQRT2), (1, 1, SQRT2)]


def neighbours(passable, r, c):
    H, W = passable.shape
    for dr, dc, cost in MOVES:
        vr, vc = r + dr, c + dc
        if not (0 <= vr < H and 0 <= vc < W) or not passable[vr, vc]:
            continue
        if dr and dc and not (passable[r, vc] and passable[vr, c]):
            continue  # no corner cutting
        yield vr, vc, cost


def dijkstra(passable, start):
    """Plain heapq Dijkstra: dict-free full distance grid (inf = unreachable). Start counts passable."""
    passable = passable.copy()
    passable[start] = True
    dist = np.full(passable.shape, math.inf)
    dist[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        for vr, vc, cost in neighbours(passable, r, c):
            nd = d + cost
            if nd < dist[vr, vc]:
                dist[vr, vc] = nd
                heapq.heappush(heap, (nd, (vr, vc)))
    return dist


def astar_ref(passable, start, goal):
    """Plain heapq A* with the octile heuristic; returns the path length (inf when unreachable)."""
    passable = passable.copy()
    passable[start] = True
    if not passable[goal]:
        return math.inf

    def h(r, c):
        dr, dc = abs(r - goal[0]), abs(c - goal[1])
        return dr + dc + (SQRT2 - 2.0) * min(dr, dc)

    g = {start: 0.0}
    closed = set()
    heap = [(h(*start), start)]
    while heap:
        _, u = heapq.heappop(heap)
        if u in closed:
            continue
        if u == goal:
            return g[u]
        closed.add(u)
        for vr, vc, cost in neighbours(passable, *u):
            nd = g[u] + cost
            if nd < g.get((vr, vc), math.inf):
                g[(vr, vc)] = nd
                heapq.heappush(heap, (nd + h(vr, vc), (vr, vc)))
    return math.inf


def frontier_ref(free, unknown, connectivity=8):
    """Per-cell loop: free cells with an unknown 4/8-neighbour."""
    H, W = free.shape
    out = np.zeros((H, W), bool)
    offs = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    if connectivity == 8:
        offs += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    for r in range(H):
        for c in range(W):
            if free[r, c]:
                for dr, dc in offs:
                    vr, vc = r + dr, c + dc
                    if 0 <= vr < H and 0 <= vc < W and unknown[vr, vc]:
                        out[r, c] = True
                        break
    return out


def clusters_ref(mask):
    """Queue BFS 8-connected components: list of clusters, each a list of (row, col), in scan order."""
    H, W = mask.shape
    seen = np.zeros((H, W), bool)
    clusters = []
    for r in range(H):
        for c in range(W):
            if mask[r, c] and not seen[r, c]:
                comp = []
                q = deque([(r, c)])
                seen[r, c] = True
                while q:
                    u = q.popleft()
                    comp.append(u)
                    for dr in (-1, 0, 1):
                        for dc in (-1, 0, 1):
                            vr, vc = u[0] + dr, u[1] + dc
                            if 0 <= vr < H and 0 <= vc < W and mask[vr, vc] and not seen[vr, vc]:
                                seen[vr, vc] = True
                                q.append((vr, vc))
                clusters.append(comp)
    return clusters


def cluster_summary_ref(prob, free, unknown, dist):
    """Per cluster: (size, centroid, target, dist, uncertainty) the slow way, keyed by frozenset of cells."""
    H, W = free.shape
    out = {}
    for comp in clusters_ref(frontier_ref(free, unknown)):
        cells = np.array(comp)
        cen = cells.mean(axis=0)
        best = None
        for r, c in sorted(comp, key=lambda rc: rc[0] * W + rc[1]):
            if not math.isfinite(dist[r, c]):
                continue
            d2 = (r - cen[0]) ** 2 + (c - cen[1]) ** 2
            if best is None or d2 < best[0]:
                best = (d2, (r, c))
        per_cell = []
        for r, c in comp:
            vals = [abs(0.5 - float(prob[vr, vc]))
                    for vr in range(r - 1, r + 2) for vc in range(c - 1, c + 2)
                    if (vr, vc) != (r, c) and 0 <= vr < H and 0 <= vc < W and unknown[vr, vc]]
            per_cell.append(sum(vals) / max(len(vals), 1))
        target = best[1] if best else (-1, -1)
        out[frozenset(comp)] = (len(comp), cen, target, dist[target] if best else math.inf, float(np.mean(per_cell)))
    return out


def find_clusters_scipy(prob, free, unknown, dist, w_prob, w_dis, meters_per_pixel):
    """``find_clusters`` + the Eq. 7 choice the way a scipy user would write them: whole-map
    ``scipy.ndimage`` calls (binary dilation for frontier cells, ``label`` for 8-connected clusters,
    ``sum_labels`` / ``center_of_mass`` / ``mean`` / ``minimum`` per cluster). The strong vectorised
    reference of ``benchmarks/explore.py``; a dict of the full outputs, clusters in label order.
    The target is the reachable cell nearest the centroid, ties to the first cell in raster order."""
    from scipy import ndimage

    k8 = np.ones((3, 3), bool)
    ring = k8.astype(np.float64)
    ring[1, 1] = 0.0
    front = free & ndimage.binary_dilation(unknown, structure=k8)
    labels, n = ndimage.label(front, structure=k8)
    idx = np.arange(1, n + 1)
    if n == 0:
        e = np.zeros(0)
        return {"frontier": front, "labels": labels, "size": e.astype(np.int64), "centroid": e.reshape(0, 2),
                "target": e.reshape(0, 2).astype(np.int64), "dist": e, "uncertainty": e,
                "chosen": np.array([-1, -1])}
    size = ndimage.sum_labels(front, labels, idx).astype(np.int64)
    centroid = np.asarray(ndimage.center_of_mass(front, labels, idx), np.float64).reshape(n, 2)
    dev = np.where(unknown, np.abs(0.5 - prob.astype(np.float64)), 0.0)
    per_cell = (ndimage.correlate(dev, ring, mode="constant")
                / np.maximum(ndimage.correlate(unknown.astype(np.float64), ring, mode="constant"), 1.0))
    uncertainty = np.asarray(ndimage.mean(per_cell, labels, idx), np.float64).reshape(n)
    rr, cc = np.nonzero(front)
    lab = labels[rr, cc]
    d2 = np.full(front.shape, np.inf)
    d2[rr, cc] = np.where(np.isfinite(dist[rr, cc]),
                          (rr - centroid[lab - 1, 0]) ** 2 + (cc - centroid[lab - 1, 1]) ** 2, np.inf)
    best = np.asarray(ndimage.minimum(d2, labels, idx), np.float64).reshape(n)
    reach = np.isfinite(best)
    hit = np.flatnonzero(front & (d2 == np.where(reach, best, -1.0)[labels - 1]))
    hit_lab, first = np.unique(labels.ravel()[hit], return_index=True)
    target = np.full((n, 2), -1, np.int64)
    target[hit_lab - 1] = np.stack(np.divmod(hit[first], front.shape[1]), axis=1)
    tdist = np.where(reach, dist[target[:, 0], target[:, 1]], np.inf)
    cost = w_prob * uncertainty + w_dis * tdist * meters_per_pixel
    chosen = target[int(np.argmin(cost))] if n and np.isfinite(cost).any() else np.array([-1, -1])
    return {"frontier": front, "labels": labels, "size": size, "centroid": centroid, "target": target,
            "dist": tdist, "uncertainty": uncertainty, "chosen": chosen}


def same_clusters(ours, ref) -> str | None:
    """None when a ``Clusters`` (all clusters kept) and ``find_clusters_scipy``'s dict describe the
    same clusters (the same cells, sizes, centres, targets, distances, uncertainty), else what differs.
    Labels may be numbered differently: clusters are matched through their cells."""
    front = ours.labels > 0
    if not np.array_equal(front, ref["frontier"]):
        return "frontier cells differ"
    if ours.n != len(ref["size"]):
        return f"{ours.n} clusters, reference {len(ref['size'])}"
    a, b = ours.labels[front], ref["labels"][front]
    pairs = np.unique(np.stack([a, b], axis=1), axis=0)
    if len(pairs) != ours.n or len(np.unique(pairs[:, 1])) != ours.n:
        return "cluster cells differ"
    to_ref = np.empty(ours.labels.max() + 1, np.int64)
    to_ref[pairs[:, 0]] = pairs[:, 1] - 1
    j = to_ref[ours.ids]
    checks = {"size": np.array_equal(ours.size, ref["size"][j]),
              "centroid": np.allclose(ours.centroid, ref["centroid"][j], rtol=0, atol=1e-9),
              "target": np.array_equal(ours.target, ref["target"][j]),
              "dist": np.array_equal(ours.dist, ref["dist"][j]),
              "uncertainty": np.allclose(ours.uncertainty, ref["uncertainty"][j], rtol=0, atol=1e-12)}
    bad = [k for k, ok in checks.items() if not ok]
    return f"cluster {', '.join(bad)} differ" if bad else None
