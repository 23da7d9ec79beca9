"""Per-episode efficiency figures: where an explorer's time goes, beyond the time itself.

* ``path_per_covered_m2`` (m/m²): path driven per square metre of the region the LiDAR saw. A
  sweep with a swath of width w covers w m² per metre, so 1/w is what a perfect lawnmower needs
  (0.125 m/m² for an 8 m swath); oscillating between frontier fragments shows up here first.
* ``replans_per_min``: planning calls per simulated minute.
* ``turn_share``: share of the simulated time spent rotating in place (the motion model turns
  before every heading change, so zig-zag grid paths cost time without covering anything).
* ``targets_abandoned``: waypoints given up before they were reached (made invalid by a later scan
  or prediction, or banned after a collision / no progress).
"""

from __future__ import annotations

EFFICIENCY_KEYS = ("path_per_covered_m2", "replans_per_min", "turn_share", "targets_abandoned")


def efficiency(path_length_m: float, covered_m2: float, plans: int, sim_time_s: float, turn_time_s: float,
               targets_abandoned: int) -> dict[str, float]:
    """The four figures of one episode (NaN where the denominator is 0)."""
    nan = float("nan")
    return {
        "path_per_covered_m2": path_length_m / covered_m2 if covered_m2 > 0 else nan,
        "replans_per_min": 60.0 * plans / sim_time_s if sim_time_s > 0 else nan,
        "turn_share": turn_time_s / sim_time_s if sim_time_s > 0 else nan,
        "targets_abandoned": float(targets_abandoned),
    }
