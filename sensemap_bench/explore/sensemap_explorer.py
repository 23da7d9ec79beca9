"""The SenseMap explorer (paper Alg. 1, Sec. 4.4): frontier exploration on a fused *predicted* map.

Global probability map ``M_PROB`` starts at 0.5 everywhere. After a scan (every ``predict_every``
steps) the robot-centred crop of the observation map goes through the predictor and is fused over the
crop's on-map part (Eq. 6)::

    M_PROB = α · pred + (1 − α) · M_PROB            (α = 0.25)

With ``observed_override`` (our addition, not in Alg. 2) the cells the LiDAR actually saw are then
set to what it saw (0 or 1): ``M_PROB[seen] = obs[seen]``, after every fusion *and* after every scan
(wherever either wrote), so an observation always wins over any prediction (a prediction can only
fill cells no beam reached), and a wall seen late immediately closes predicted-free paths through
it. Without it M_PROB is Eq. 6 alone, as Alg. 2 writes it: starting from 0.5 with α = 0.25, a cell
needs about six fusions of a "free" prediction before it falls below τ = 0.1.

Classes: free ``M < τ`` (0.1), obstacle ``M > ν`` (0.5), uncertain in between (unknown 0.5 is
uncertain). Frontiers lie between free and uncertain; clusters are 8-connected; a cluster's cost is
Eq. 7, ``w_prob·|0.5 − M_PROB| + w_dis·C.dis``, with |0.5 − M| averaged over the uncertain cells
bordering the cluster and C.dis in metres (weights per metre, i.e. scaled by the map resolution):
``distance="path"`` the path length to the waypoint (ours), ``"centroid"`` the straight-line
distance to the cluster's centroid (the paper, source line 233); the waypoint is the cheapest
cluster's reachable cell nearest its centroid. The
final reconstructed map is ``M_PROB < binarize_at`` (0.5: a cell never predicted, still exactly 0.5,
is not claimed free).

The predictor is injected: any callable ``f(onehot) -> prob`` with ``onehot`` a float32 (3, S, S)
crop (channels free, unknown, obstacle) and ``prob`` a (S, S) obstacle probability. A predictor may
define ``set_origin(r0, c0)`` (the crop's top-left map cell), called before each prediction; the
ground-truth oracle uses it, learned models do not need it.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from sensemap_bench.explore.crop import Bounds, window
from sensemap_bench.explore.frontier_explorer import FrontierExplorerBase
from sensemap_bench.explore.frontiers import Clusters
from sensemap_bench.world.observation import local_crop, to_onehot
from sensemap_bench.world.types import UNKNOWN, Pose

Predictor = Callable[[np.ndarray], np.ndarray]


class SenseMapExplorer(FrontierExplorerBase):
    """Frontier exploration on the fused prediction map (module docstring for the rules)."""

    name = "sensemap"
    ra_map = "reconstruction (binarised M_PROB < binarize_at, Alg. 2 line 229)"

    def __init__(self, predictor: Predictor, crop_px: int, alpha: float = 0.25, tau: float = 0.1,
                 nu: float = 0.5, w_prob: float = 1.0, w_dis: float = 1.0, predict_every: int = 1,
                 binarize_at: float = 0.5, observed_override: bool = True, **base):
        super().__init__(**base)
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"explorer.alpha: expected in (0, 1], got {alpha}")
        if not 0.0 <= tau < nu <= 1.0:
            raise ValueError(f"explorer.tau/nu: expected 0 <= tau < nu <= 1, got tau={tau}, nu={nu}")
        if w_dis <= 0 or w_prob < 0:
            raise ValueError(f"explorer.w_dis must be > 0 and w_prob >= 0 (Eq. 7), got w_dis={w_dis}, w_prob={w_prob}")
        if crop_px <= 0 or crop_px % 2 or predict_every < 1:
            raise ValueError(f"explorer.crop_px must be even and > 0 and predict_every >= 1, got {crop_px}, {predict_every}")
        self.predictor = predictor
        self.crop_px = int(crop_px)
        self.alpha, self.tau, self.nu = float(alpha), float(tau), float(nu)
        self.w_prob, self.w_dis = float(w_prob), float(w_dis)
        self.predict_every = int(predict_every)
        self.binarize_at = float(binarize_at)
        self.observed_override = bool(observed_override)

    def reset(self, shape, meters_per_pixel, robot_radius_px, margin_px: float = 1.0) -> None:
        """Reset for a new episode, clearing the fused prediction map."""
        super().reset(shape, meters_per_pixel, robot_radius_px, margin_px)
        self.prob = np.full(self.shape, UNKNOWN, dtype=np.float32)
        self.last_prediction = np.full(self.shape, UNKNOWN, dtype=np.float32)

    def observe(self, obs: np.ndarray, pose: Pose, step: int, changed: Bounds | None = None) -> None:
        """Update the observation and, when due, predict around the robot and fuse the prediction into the
        planning map."""
        super().observe(obs, pose, step, changed)
        # Seen cells can differ from M_PROB only where this scan wrote or this fusion blended (all
        # others were reset after earlier steps): the reset is done there, over the whole map if unknown.
        touched = changed if changed is not None else Bounds(0, self.shape[0], 0, self.shape[1])
        if step % self.predict_every == 0:
            touched = touched.union(self._predict_and_fuse(obs, pose))
        if not self.observed_override:
            return
        t0 = time.perf_counter()
        sl = touched.slices
        np.copyto(self.prob[sl], obs[sl], where=obs[sl] != UNKNOWN)
        self.stats.fusion_s += time.perf_counter() - t0

    def _predict_and_fuse(self, obs: np.ndarray, pose: Pose) -> Bounds:
        """Eq. 6 over the crop's on-map part; returns that part's box."""

        win = window(self.shape, pose, self.crop_px)  # the same placement as world.observation.local_crop
        x = to_onehot(local_crop(obs, pose, self.crop_px // 2, UNKNOWN)).astype(np.float32)
        if hasattr(self.predictor, "set_origin"):
            self.predictor.set_origin(win.r0, win.c0)
        t0 = time.perf_counter()
        pred = np.asarray(self.predictor(x), dtype=np.float32)
        t1 = time.perf_counter()
        if pred.shape != (self.crop_px, self.crop_px):
            raise ValueError(f"predictor returned shape {pred.shape}, expected {(self.crop_px, self.crop_px)}")
        part = pred[win.crop_sl]
        dst = self.prob[win.map_sl]
        dst *= 1.0 - self.alpha
        dst += self.alpha * part
        self.last_prediction[win.map_sl] = part
        self.stats.predictions += 1
        self.stats.prediction_s += t1 - t0
        self.stats.fusion_s += time.perf_counter() - t1
        box = Bounds.of_slices(win.map_sl)
        self.extend_known(box)
        return box

    def planning_map(self) -> np.ndarray:
        """The fused occupancy probability map the planner works on."""
        return self.prob

    def classify(self, m: np.ndarray):
        """Split probability map ``m`` into (free, unknown, obstacle) masks: free below ``tau``, obstacle
        above ``nu``."""
        free = m < self.tau
        obstacle = m > self.nu
        return free, ~(free | obstacle), obstacle

    def score_terms(self, clusters: Clusters) -> tuple[np.ndarray, float]:
        """Per-cluster Eq. 7 terms (uncertainty and distance weights) for ``clusters``."""
        return eq7_terms(clusters.uncertainty, self.w_prob, self.w_dis, self.mpp)

    def reconstruction(self) -> np.ndarray:
        """The predicted map binarised at ``binarize_at``: True where free."""
        return self.prob < self.binarize_at

    def prediction_map(self) -> np.ndarray:
        """The last prediction, for pictures."""
        return self.last_prediction


def eq7_terms(uncertainty: np.ndarray, w_prob: float, w_dis: float, meters_per_pixel: float
              ) -> tuple[np.ndarray, float]:
    """Paper Eq. 7, ``C = w_prob·|0.5 − M_PROB| + w_dis·C.dis`` with C.dis in metres, as the (a, b) of
    ``a + b·dist`` (dist in pixels; inf = unreachable) that ``FrontierExplorerBase.score`` takes:
    a = w_prob·|0.5 − M| of each cluster, b = w_dis per pixel."""
    return w_prob * uncertainty, w_dis * meters_per_pixel


class GroundTruthPredictor:
    """The perfect predictor: returns the true occupancy of the crop (outside the map = obstacle).

    For tests and as an upper bound: with it, the SenseMap explorer shows what prediction can buy at
    best. The explorer tells it where the crop lies via ``set_origin``.
    """

    def __init__(self, grid: np.ndarray):
        self.grid = np.asarray(grid)
        self.origin = (0, 0)

    def set_origin(self, r0: int, c0: int) -> None:
        """Top-left (row, col) of the next crop in the full map."""
        self.origin = (int(r0), int(c0))

    def __call__(self, onehot: np.ndarray) -> np.ndarray:
        """The ground-truth map under the crop at the current origin (occupied outside the map): an oracle
        predictor for upper bounds and tests."""
        side = onehot.shape[-1]
        r0, c0 = self.origin
        out = np.ones((side, side), dtype=np.float32)
        H, W = self.grid.shape
        mr0, mr1 = max(r0, 0), min(r0 + side, H)
        mc0, mc1 = max(c0, 0), min(c0 + side, W)
        if mr0 < mr1 and mc0 < mc1:
            out[mr0 - r0 : mr1 - r0, mc0 - c0 : mc1 - c0] = self.grid[mr0:mr1, mc0:mc1]
        return out
