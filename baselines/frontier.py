"""The classic frontier explorer (Yamauchi 1997): go to the nearest reachable frontier cluster.

Frontier cells are free cells of the observation map next to unknown ones, grouped into 8-connected
clusters; the waypoint is the reachable cell of a cluster nearest to its centroid, and the cluster
chosen is the one with the shortest *path* to that cell (one Dijkstra from the robot gives all of
them). All the machinery is shared with the SenseMap explorer in
:class:`sensemap_bench.explore.frontier_explorer.FrontierExplorerBase`; this class only names the choices.
"""

from __future__ import annotations

from sensemap_bench.explore.frontier_explorer import FrontierExplorerBase


class FrontierExplorer(FrontierExplorerBase):
    """Plans on the LiDAR observation map (free 0, unknown 0.5, obstacle 1); cost = path length.

    The base class's defaults *are* the classic choices (classify by the observed values, score by
    path length, reconstruct from what was seen), so this class only names them.
    """

    name = "frontier"
