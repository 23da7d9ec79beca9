"""Final-map pictures in the paper's Fig. 6 layout: ground truth | planning | observation | prediction | binarised.

Colours follow the dataset convention (RGB as a viewer shows it): free blue, unknown green, obstacle
red for one-hot maps; probability maps are grey (white free → black obstacle); the trajectory is
drawn in yellow on the ground-truth and observation panels, start as a white dot.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

_FREE_BGR = (255, 0, 0)
_UNK_BGR = (0, 255, 0)
_OBS_BGR = (0, 0, 255)


def onehot_bgr(m: np.ndarray) -> np.ndarray:
    """Observation-style map → BGR image (free blue, unknown green, obstacle red)."""
    out = np.empty(m.shape + (3,), np.uint8)
    out[:] = _UNK_BGR
    out[m == 0.0] = _FREE_BGR
    out[m == 1.0] = _OBS_BGR
    return out


def prob_bgr(p: np.ndarray) -> np.ndarray:
    """Occupancy probabilities ``p`` as a BGR image: free white, occupied black."""
    g = np.clip(255.0 * (1.0 - p), 0, 255).astype(np.uint8)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)


def _trajectory(img: np.ndarray, traj: np.ndarray | None) -> None:
    if traj is None or len(traj) < 1:
        return
    pts = np.round(traj[:, :2] * 16).astype(np.int32).reshape(-1, 1, 2)
    if len(pts) > 1:
        cv2.polylines(img, [pts], False, (0, 255, 255), 1, cv2.LINE_AA, shift=4)
    cv2.circle(img, tuple(int(v) for v in np.round(traj[0, :2])), 3, (255, 255, 255), -1)


def final_maps_image(maps: dict, trajectory: np.ndarray | None = None, max_side: int = 512) -> np.ndarray:
    """One BGR strip of five panels with titles; large maps are scaled down (nearest)."""
    gt = maps["ground_truth"]
    panels = [
        ("ground truth", onehot_bgr(gt.astype(np.float32))),
        ("planning map", prob_bgr(maps["planning"])),
        ("observation", onehot_bgr(maps["observation"])),
        ("prediction", prob_bgr(maps["prediction"]) if maps.get("prediction") is not None
         else np.full(gt.shape + (3,), 128, np.uint8)),
        ("binarised", onehot_bgr(np.where(maps["binarised"], 0.0, 1.0).astype(np.float32))),
    ]
    _trajectory(panels[0][1], trajectory)
    _trajectory(panels[2][1], trajectory)
    scale = min(1.0, max_side / max(gt.shape))
    out = []
    for title, img in panels:
        if scale < 1.0:
            img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        bar = np.full((22, img.shape[1], 3), 255, np.uint8)
        cv2.putText(bar, title, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        sep = np.full((img.shape[0] + 22, 4, 3), 255, np.uint8)
        out += [np.vstack([bar, img]), sep]
    return np.hstack(out[:-1])


def save_final_maps(path: str | Path, maps: dict, trajectory: np.ndarray | None = None) -> Path:
    """Save the episode's final ``maps`` side by side (with the ``trajectory`` drawn, if given) as one PNG;
    returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), final_maps_image(maps, trajectory)):
        raise OSError(f"could not write {path}")
    return path


def coverage_curves_image(path: str | Path, grid_s: np.ndarray, curves: dict[str, np.ndarray]) -> Path:
    """Mean coverage-vs-time per explorer (±1 std band), matplotlib, headless."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    for name, c in curves.items():
        c = np.atleast_2d(c)
        m, s = c.mean(axis=0), c.std(axis=0)
        ax.plot(grid_s, m, label=f"{name} (n={len(c)})")
        ax.fill_between(grid_s, m - s, m + s, alpha=0.2)
    ax.set_xlabel("simulated exploration time [s]")
    ax.set_ylabel("coverage ρ")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
