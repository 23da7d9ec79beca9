"""360° LiDAR on an occupancy grid, occlusion-exact, with a gap-free seen region (paper Eq. 1, Sec. 3).

Kernel (numba, compiled once and cached): every ray is an exact grid traversal (Amanatides & Woo): it
visits every cell the ray's line passes through, in order, and stops in the first obstacle cell, which
is marked obstacle; the cells before it are marked free. When a ray passes exactly through a cell
corner, both side cells are tested, so it can never slip between two diagonally touching obstacle
cells: nothing behind a one-cell wall (straight or diagonal) is ever marked.

Gap filling: 720 beams are 0.5° apart, i.e. 2.8 px apart at 320 px, so beams alone miss cells between
them. Between each pair of consecutive beams, dyadic levels of interpolating rays are cast (level l
halves the angular gap and starts at rho_l = 2^(l-1) * fill_spacing_px / dtheta, where the gap would
exceed ``fill_spacing_px``), up to the longer of the two beam ranges; a level-l ray starts at rho_l
only when both rays bounding its gap are unobstructed to rho_l + 2 px (a cell obstructing it earlier
would have stopped one of them), otherwise at the sensor. Rays are thus never more than
``fill_spacing_px`` apart anywhere inside the region between consecutive beam end points, and near
the robot (where beams are dense) nothing extra is cast.

Marking: a traversed cell is marked only by rays whose direction lies within half the local angular
spacing (times ``angular_slack``) of the cell centre's direction, i.e. each cell is judged by its
angularly nearest ray(s). That makes the seen set match centre-visibility (what the per-cell oracle
in the tests computes) to within a sub-pixel band along shadow edges, instead of marking every cell a
ray merely clips. Only cells whose centre is within ``range_px`` of the sensor are marked.

Noise: a beam's range is ``min(true_hit + N(0, σ), true_hit)`` (clipped at 0): a noisy return can come
early (a phantom obstacle in free space, marked 1) but never passes through the wall that reflected it,
so occlusion stays exact. Interpolating rays are noise-free.

Map update rule (``update``): seen free cells become 0.0 unless they already hold 1.0; hit cells become
1.0. Obstacles are sticky: a later (noisy, grazing) beam cannot erase a seen wall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from sensemap_bench.world.types import Pose

UNSEEN, SEEN_FREE, SEEN_OBSTACLE = 0, 1, 2


@dataclass(eq=False)
class Scan:
    """One scan as a bounding-box-local label patch: ``labels[r, c]`` describes grid cell
    ``(offset[0] + r, offset[1] + c)``; 0 unseen, 1 seen free, 2 or 3 seen obstacle (3: also
    traversed as free by another ray of this scan; obstacle wins, as in ``update``)."""

    offset: tuple[int, int]
    labels: np.ndarray
    ranges: np.ndarray
    angles: np.ndarray
    pose: Pose

    @property
    def free(self) -> np.ndarray:
        """Cells seen free."""
        return self.labels == SEEN_FREE

    @property
    def obstacle(self) -> np.ndarray:
        """Cells seen as obstacle."""
        return self.labels >= SEEN_OBSTACLE

    @property
    def seen(self) -> np.ndarray:
        """Cells the scan saw at all."""
        return self.labels != UNSEEN

    def to_full(self, shape: tuple[int, int]) -> np.ndarray:
        """The labels pasted into a full-size uint8 array (for tests and pictures)."""
        out = np.zeros(shape, dtype=np.uint8)
        r0, c0 = self.offset
        h, w = self.labels.shape
        out[r0 : r0 + h, c0 : c0 + w] = self.labels
        return out


@nb.njit(cache=True, nogil=True)
def _put(r, c, lab, obs, update, lr0, lc0, value):
    # Labels are OR-ed (1 free, 2 obstacle, 3 = both -> obstacle): obstacle wins, no branch.
    lab[r - lr0, c - lc0] |= value
    if update:
        if value == SEEN_OBSTACLE:
            obs[r, c] = 1.0
        else:
            v = obs[r, c]
            obs[r, c] = v if v == 1.0 else 0.0


@nb.njit(cache=True, nogil=True)
def _put_in_range(r, c, lab, obs, update, lr0, lc0, value, px, py, l2):
    dx = c + 0.5 - px
    dy = r + 0.5 - py
    if dx * dx + dy * dy <= l2:
        _put(r, c, lab, obs, update, lr0, lc0, value)


@nb.njit(cache=True, nogil=True)
def _near(r, c, px, py, dx, dy, tau):
    """Whether the cell centre lies within the ray's angular cell: |sin(angle to the ray)| <= tau."""
    ex = c + 0.5 - px
    ey = r + 0.5 - py
    d = ex * dy - ey * dx
    return d * d <= tau * tau * (ex * ex + ey * ey) + 1e-12


@nb.njit(cache=True, nogil=True)
def _ray(grid, px, py, dx, dy, t0, limit, lab, obs, update, lr0, lc0, l2, range_px, mark, phantom, alpha0, rho1):
    """Exact traversal of one ray from distance ``t0`` to ``limit`` px. Returns the distance at which
    it entered an obstacle cell or left the grid, or ``limit`` when it got there unobstructed.
    ``mark`` False only measures; ``phantom`` marks the cell at ``limit`` as an obstacle (noise)."""
    h, w = grid.shape
    x = px + t0 * dx
    y = py + t0 * dy
    ix = int(np.floor(x))
    iy = int(np.floor(y))
    if ix < 0 or iy < 0 or ix >= w or iy >= h:
        return t0
    if grid[iy, ix] != 0:
        if mark:
            _put_in_range(iy, ix, lab, obs, update, lr0, lc0, SEEN_OBSTACLE, px, py, l2)
        return t0
    inf = 1e30
    if dx > 0:
        sx = 1
        tdx = 1.0 / dx
        tmx = t0 + (ix + 1 - x) * tdx
        tex = (w - px) * tdx
    elif dx < 0:
        sx = -1
        tdx = -1.0 / dx
        tmx = t0 + (x - ix) * tdx
        tex = px * tdx
    else:
        sx = 0
        tdx = inf
        tmx = inf
        tex = inf
    if dy > 0:
        sy = 1
        tdy = 1.0 / dy
        tmy = t0 + (iy + 1 - y) * tdy
        tey = (h - py) * tdy
    elif dy < 0:
        sy = -1
        tdy = -1.0 / dy
        tmy = t0 + (y - iy) * tdy
        tey = py * tdy
    else:
        sy = 0
        tdy = inf
        tmy = inf
        tey = inf
    t_exit = min(tey, tex)
    lim = min(t_exit, limit)
    near = range_px - 2.0  # beyond this, cells may have their centre out of range: test each
    # Angular half-width of this ray's cell: rays are alpha0*2 apart up to rho1, then each dyadic
    # level halves the spacing (see _scan_kernel); using t - 1.5 keeps the coarser (safe) width.
    tau = alpha0
    rho_next = rho1
    while t0 - 1.5 > rho_next:
        tau *= 0.5
        rho_next *= 2.0
    while True:
        t = min(tmy, tmx)
        if t - 1.5 > rho_next:
            tau *= 0.5
            rho_next *= 2.0
        if t >= lim:
            if t >= limit:
                if mark and _near(iy, ix, px, py, dx, dy, tau):
                    _put_in_range(iy, ix, lab, obs, update, lr0, lc0, SEEN_OBSTACLE if phantom else SEEN_FREE, px, py, l2)
                return limit
            if mark and _near(iy, ix, px, py, dx, dy, tau):
                _put_in_range(iy, ix, lab, obs, update, lr0, lc0, SEEN_FREE, px, py, l2)
            return t  # leaves the grid: the edge acts as an (unmarked) obstacle
        if mark and _near(iy, ix, px, py, dx, dy, tau):
            if t < near:
                _put(iy, ix, lab, obs, update, lr0, lc0, SEEN_FREE)
            else:
                _put_in_range(iy, ix, lab, obs, update, lr0, lc0, SEEN_FREE, px, py, l2)
        if abs(tmx - tmy) < 1e-9:
            # Exactly through a cell corner: blocked if either side cell is an obstacle.
            ax = ix + sx
            ay = iy + sy
            bx = grid[iy, ax] != 0
            by = grid[ay, ix] != 0
            if bx or by:
                if mark:
                    if bx and _near(iy, ax, px, py, dx, dy, tau):
                        _put_in_range(iy, ax, lab, obs, update, lr0, lc0, SEEN_OBSTACLE, px, py, l2)
                    if by and _near(ay, ix, px, py, dx, dy, tau):
                        _put_in_range(ay, ix, lab, obs, update, lr0, lc0, SEEN_OBSTACLE, px, py, l2)
                return t
            ix = ax
            iy = ay
            tmx += tdx
            tmy += tdy
        elif tmx < tmy:
            ix += sx
            tmx += tdx
        else:
            iy += sy
            tmy += tdy
        if grid[iy, ix] != 0:
            if mark and _near(iy, ix, px, py, dx, dy, tau):
                _put_in_range(iy, ix, lab, obs, update, lr0, lc0, SEEN_OBSTACLE, px, py, l2)
            return t


@nb.njit(cache=True, nogil=True)
def _scan_kernel(grid, px, py, angles, noise, range_px, fill_spacing, lab, lr0, lc0, obs, update, ranges, ext,
                 slack):
    """All beams, then the hierarchical interpolating rays; ``ext`` gets the bbox of all ray ends."""
    n = angles.shape[0]
    l2 = range_px * range_px
    # Cells are marked only by the rays angularly nearest to their centre (half the local spacing,
    # +0.1% slack), which keeps the seen set close to centre visibility (the oracle's criterion).
    dtheta0 = 2.0 * np.pi / n
    alpha0 = 0.5 * dtheta0 * slack
    rho1 = fill_spacing / dtheta0
    noisy = False
    for i in range(n):
        if noise[i] != 0.0:
            noisy = True
            break
    for i in range(n):
        dx = np.cos(angles[i])
        dy = np.sin(angles[i])
        if noisy:
            hit = _ray(grid, px, py, dx, dy, 0.0, range_px, lab, obs, update, lr0, lc0, l2, range_px, False, False, alpha0, rho1)
            r = hit + noise[i] if noise[i] < 0.0 else hit
            r = max(r, 0.0)
            phantom = r < hit
            _ray(grid, px, py, dx, dy, 0.0, r if phantom else range_px, lab, obs, update, lr0, lc0, l2,
                 range_px, True, phantom, alpha0, rho1)
        else:
            r = _ray(grid, px, py, dx, dy, 0.0, range_px, lab, obs, update, lr0, lc0, l2, range_px, True, False, alpha0, rho1)
        ranges[i] = r
        _extend(ext, px + r * dx, py + r * dy)
    # Interpolating rays, dyadic levels: a level-l ray halves a gap that reaches fill_spacing at
    # rho_l = 2^(l-1) * fill_spacing / dtheta; it starts there when both rays bounding its gap are
    # unobstructed to rho_l + 2 (an obstacle cell crossing the thin wedge before rho_l would have
    # stopped one of them), otherwise it starts at the sensor.
    sub = np.empty(65)
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        a0 = angles[i]
        da = angles[j] - a0
        if j == 0:
            da += 2.0 * np.pi
        rmax = max(ranges[j], ranges[i])
        need = rmax * da / fill_spacing
        if need <= 1.0:
            continue
        m = 0
        while (1 << m) < need and m < 6:
            m += 1
        k = 1 << m
        sub[0] = ranges[i]
        sub[k] = ranges[j]
        for lvl in range(1, m + 1):
            stride = k >> lvl
            rho = (1 << (lvl - 1)) * fill_spacing / da
            for s in range(stride, k, 2 * stride):
                a = a0 + da * s / k
                dx = np.cos(a)
                dy = np.sin(a)
                lo = min(sub[s + stride], sub[s - stride])
                t0 = rho if lo >= rho + 2.0 else 0.0
                if t0 >= rmax:
                    sub[s] = lo
                    continue
                r = _ray(grid, px, py, dx, dy, t0, rmax, lab, obs, update, lr0, lc0, l2, range_px, True, False, alpha0, rho1)
                sub[s] = r
                _extend(ext, px + r * dx, py + r * dy)


@nb.njit(cache=True, nogil=True)
def _extend(ext, x, y):
    ext[0] = min(ext[0], x)
    ext[1] = max(ext[1], x)
    ext[2] = min(ext[2], y)
    ext[3] = max(ext[3], y)


class Lidar:
    """A 360° range sensor: ``beams`` evenly spaced beams (angular resolution 360°/beams) of range
    ``range_px``, Gaussian range noise ``noise_std_px`` (seeded), gap-free fill (module docstring)."""

    def __init__(self, beams: int = 720, range_px: float = 320, noise_std_px: float = 0.0, seed: int = 0,
                 fill_spacing_px: float = 0.35, angular_slack: float = 1.001):
        if beams < 3:
            raise ValueError(f"Lidar.beams: expected >= 3, got {beams}")
        if range_px <= 0:
            raise ValueError(f"Lidar.range_px: expected > 0, got {range_px}")
        if not 0 < fill_spacing_px <= 1.0:
            raise ValueError(f"Lidar.fill_spacing_px: expected in (0, 1], got {fill_spacing_px}")
        self.beams = int(beams)
        self.range_px = float(range_px)
        self.noise_std_px = float(noise_std_px)
        self.fill_spacing_px = float(fill_spacing_px)
        if not 1.0 <= angular_slack <= 2.0:
            raise ValueError(f"Lidar.angular_slack: expected in [1, 2], got {angular_slack}")
        self.angular_slack = float(angular_slack)
        self.rng = np.random.default_rng(seed)
        self._base = np.arange(self.beams) * (2.0 * np.pi / self.beams)
        self._half = int(np.ceil(self.range_px)) + 2
        self._dummy = np.zeros((1, 1), dtype=np.float32)
        self._zero_noise = np.zeros(self.beams)

    @property
    def angular_resolution_deg(self) -> float:
        """Angle between neighbouring beams, in degrees."""
        return 360.0 / self.beams

    def _run(self, grid: np.ndarray, pose: Pose, obs: np.ndarray | None) -> Scan:
        if grid.dtype != np.uint8 or grid.ndim != 2:
            raise ValueError(f"Lidar: grid must be a 2-D uint8 array, got {grid.dtype} {grid.shape}")
        if obs is not None and (obs.shape != grid.shape or obs.dtype != np.float32):
            raise ValueError(f"Lidar.update: obs_map must be float32 {grid.shape}, got {obs.dtype} {obs.shape}")
        grid = np.ascontiguousarray(grid)
        angles = self._base + float(pose.theta)
        noise = (self.rng.normal(0.0, self.noise_std_px, self.beams) if self.noise_std_px > 0
                 else self._zero_noise)
        h = self._half
        lr0 = int(np.floor(pose.y)) - h
        lc0 = int(np.floor(pose.x)) - h
        lab = np.zeros((2 * h + 1, 2 * h + 1), dtype=np.uint8)
        ranges = np.empty(self.beams, dtype=np.float64)
        ext = np.array([pose.x, pose.x, pose.y, pose.y], dtype=np.float64)
        _scan_kernel(grid, float(pose.x), float(pose.y), angles, noise, self.range_px, self.fill_spacing_px,
                     lab, lr0, lc0, obs if obs is not None else self._dummy, obs is not None, ranges, ext,
                     self.angular_slack)
        # Every marked cell lies on a ray, so within the bbox of the ray end points (+1 cell margin).
        gh, gw = grid.shape
        c0 = max(int(np.floor(ext[0])) - 1 - lc0, 0, -lc0)
        c1 = min(int(np.floor(ext[1])) + 2 - lc0, lab.shape[1], gw - lc0)
        r0 = max(int(np.floor(ext[2])) - 1 - lr0, 0, -lr0)
        r1 = min(int(np.floor(ext[3])) + 2 - lr0, lab.shape[0], gh - lr0)
        patch = lab[r0:r1, c0:c1]
        return Scan((lr0 + r0, lc0 + c0), patch, ranges.astype(np.float32), angles, pose)

    def scan(self, grid: np.ndarray, pose: Pose) -> Scan:
        """What the sensor sees from ``pose`` on the true ``grid`` (nothing is written)."""
        return self._run(grid, pose, None)

    def update(self, obs_map: np.ndarray, grid: np.ndarray, pose: Pose) -> Scan:
        """Scan and write the result into ``obs_map`` in place (sticky-obstacle rule, module docstring)."""
        return self._run(grid, pose, obs_map)
