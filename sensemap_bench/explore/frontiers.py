"""Frontiers: free cells next to unknown ones, their clusters, cluster centres and costs (paper Eq. 7).

All array-in/array-out: one dilation finds the frontier cells, OpenCV's connected components groups
them, and per-cluster reductions are ``np.bincount`` / one ``lexsort`` over the frontier cells only,
so the cost grows with the frontier, not with the map (≈2 ms on 1000×1000, ``benchmarks/explore.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

_K8 = np.ones((3, 3), np.uint8)
_K4 = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)
_DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
_DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1])


def _kernel(connectivity: int) -> np.ndarray:
    if connectivity == 8:
        return _K8
    if connectivity == 4:
        return _K4
    raise ValueError(f"connectivity must be 4 or 8, got {connectivity}")


def frontier_mask(free: np.ndarray, unknown: np.ndarray, connectivity: int = 8) -> np.ndarray:
    """Free cells with at least one unknown neighbour (4- or 8-neighbourhood); bool H×W."""
    if free.shape != unknown.shape or free.ndim != 2:
        raise ValueError(f"frontier_mask: free {free.shape} and unknown {unknown.shape} must be equal 2-D shapes")
    near = cv2.dilate(unknown.view(np.uint8) if unknown.dtype == bool else unknown.astype(np.uint8),
                      _kernel(connectivity), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return np.logical_and(free, near.view(bool))


def label_clusters(mask: np.ndarray, connectivity: int = 8) -> tuple[np.ndarray, int]:
    """Connected components of ``mask``: (int32 labels, 0 = background, 1..n; n)."""
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity}")
    n, labels = cv2.connectedComponents(mask.view(np.uint8) if mask.dtype == bool else mask.astype(np.uint8), connectivity=connectivity, ltype=cv2.CV_32S)
    return labels, n - 1


@dataclass(frozen=True)
class Clusters:
    """Frontier clusters, one entry per kept cluster; entry i has label ``ids[i]`` in ``labels``.

    ``centroid`` is the mean (row, col) of the cluster's cells; ``target`` the cluster cell nearest to
    it among the reachable ones (a centroid of a curved frontier may lie in a wall or in unknown
    space, so the robot is sent to a real frontier cell); ``dist`` the path length (pixels) to
    ``target`` (inf when no cell of the cluster is reachable; in an explorer's ``last_clusters``
    exact for the chosen cluster and any as cheap, a lower bound for the others); ``uncertainty``
    the mean |0.5 − M| over the unknown/uncertain cells bordering the cluster (Eq. 7's first term;
    0 on a plain observation map, where unknown is exactly 0.5); ``origin`` the map cell of
    ``labels[0, 0]`` (clusters found in a window of the map).
    """

    labels: np.ndarray  # int32 H×W, 0 = no frontier (dropped small clusters keep their labels)
    ids: np.ndarray  # int32 (n,)
    size: np.ndarray  # int64 (n,)
    centroid: np.ndarray  # float64 (n, 2)
    target: np.ndarray  # int64 (n, 2), -1 where unreachable
    dist: np.ndarray  # float64 (n,)
    uncertainty: np.ndarray  # float64 (n,)
    origin: tuple[int, int] = (0, 0)  # the map cell of labels[0, 0] (clusters found in a window)

    def shifted(self, dr: int, dc: int) -> Clusters:
        """The same clusters in the coordinates of a map in which this window starts at (dr, dc)."""
        off = np.array([dr, dc])
        target = np.where(self.target >= 0, self.target + off, -1)
        return replace(self, centroid=self.centroid + off, target=target,
                       origin=(self.origin[0] + dr, self.origin[1] + dc))

    @property
    def n(self) -> int:
        """Number of frontier clusters."""
        return len(self.size)

    @property
    def reachable(self) -> np.ndarray:
        """Mask of the clusters the robot can reach (finite path distance)."""
        return np.isfinite(self.dist)


def find_clusters(
    prob: np.ndarray,
    free: np.ndarray,
    unknown: np.ndarray,
    dist: np.ndarray | None = None,
    min_size: int = 1,
    connectivity: int = 8,
) -> Clusters:
    """Frontier cells of (free, unknown), their 8-connected clusters, centres, distances, uncertainty.

    ``prob`` is the map the uncertainty term reads (observation or fused probability map); ``dist``
    a path-length field from the robot (inf = unreachable), or None for "everything reachable at
    distance 0" (used by tests of the geometry alone). Clusters smaller than ``min_size`` cells are
    dropped (single-cell frontiers are LiDAR speckle, not places worth driving to).
    """
    front = frontier_mask(free, unknown, connectivity)
    labels, n = label_clusters(front, 8)
    flat = np.flatnonzero(front)  # 10× faster than 2-D np.nonzero on a 1000×1000 map
    rows, cols = np.divmod(flat, front.shape[1])
    lab = labels.ravel()[flat].astype(np.int64) - 1
    size = np.bincount(lab, minlength=n).astype(np.int64)
    if n == 0:
        empty2 = np.zeros((0, 2))
        return Clusters(labels, np.zeros(0, np.int32), size, empty2, empty2.astype(np.int64), np.zeros(0),
                        np.zeros(0))
    cr = np.bincount(lab, weights=rows, minlength=n) / size
    cc = np.bincount(lab, weights=cols, minlength=n) / size
    centroid = np.stack([cr, cc], axis=1)

    # Eq. 7 uncertainty: per frontier cell, the mean |0.5 - M| over its unknown 8-neighbours, then the
    # mean over the cluster; gathered at the frontier cells only (9 lookups each), not over the map.
    H, W = front.shape
    rr = np.clip(rows[:, None] + _DR[None, :], 0, H - 1)
    cc9 = np.clip(cols[:, None] + _DC[None, :], 0, W - 1)
    inside = (rows[:, None] + _DR[None, :] == rr) & (cols[:, None] + _DC[None, :] == cc9)
    unk9 = unknown[rr, cc9] & inside
    dev9 = np.abs(0.5 - prob[rr, cc9].astype(np.float64)) * unk9
    per_cell = dev9.sum(axis=1) / np.maximum(unk9.sum(axis=1), 1)
    uncertainty = np.bincount(lab, weights=per_cell, minlength=n) / size

    # target: reachable cluster cell nearest to the centroid (lexsort by label, then distance)
    d_cell = np.zeros(len(rows)) if dist is None else dist.ravel()[flat]
    ok = np.isfinite(d_cell)
    d2 = (rows - cr[lab]) ** 2 + (cols - cc[lab]) ** 2
    d2 = np.where(ok, d2, np.inf)
    order = np.lexsort((d2, lab))
    first = order[np.searchsorted(lab[order], np.arange(n))]
    reach = ok[first]
    target = np.where(reach[:, None], np.stack([rows[first], cols[first]], axis=1), -1).astype(np.int64)
    dist_c = np.where(reach, d_cell[first], np.inf)

    keep = np.flatnonzero(size >= min_size)
    return Clusters(labels, (keep + 1).astype(np.int32), size[keep], centroid[keep], target[keep],
                    dist_c[keep], uncertainty[keep])
