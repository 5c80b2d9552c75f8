"""Pictures of an evaluation: the time-to-goal histogram and the failed runs' trajectories."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from nad.tools.evaluation.runner import RunResult

TILE_SCALE = 220.0  # pixels per metre in the grid of failed runs
MAX_TILES = 24


def write_histogram(results: list[RunResult], path: Path, goal: str) -> Path | None:
    times = [
        r.time_to_goal for r in results if r.outcome == "success" and r.time_to_goal is not None
    ]
    if not times:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2), dpi=100)
    ax.hist(times, bins=min(30, max(5, len(times) // 3)), color="#3a7bd5", edgecolor="white")
    ax.set_xlabel("time to goal, simulated s")
    ax.set_ylabel("runs")
    ax.set_title(f"{goal}: {len(times)} of {len(results)} runs reached (ground truth)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _tile(result: RunResult) -> np.ndarray:
    from nad.sim.render import top_down
    from nad.sim.world import World

    world = World.from_scenario(result.scenario)
    image = top_down(world, scale=TILE_SCALE, trajectory=result.trajectory or None)
    # The bricks where the run left them: a ring at each final position.
    h = image.shape[0]
    for x, y in result.bricks.values():
        px = (round(24 + x * TILE_SCALE), round(h - 24 - y * TILE_SCALE))
        cv2.circle(image, px, 6, (0, 0, 0), 2, cv2.LINE_AA)
    label = f"{Path(result.scenario).stem}: {result.outcome}"
    cv2.rectangle(image, (0, 0), (image.shape[1], 18), (255, 255, 255), -1)
    cv2.putText(
        image, label[:48], (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 160), 1, cv2.LINE_AA
    )
    return image


def write_failure_grid(results: list[RunResult], path: Path) -> Path | None:
    """Top-down pictures of the runs that did not succeed (start layout, path, bricks' end)."""
    failed = [r for r in results if r.outcome not in ("success", "error")][:MAX_TILES]
    if not failed:
        return None
    tiles = [_tile(r) for r in failed]
    h = max(t.shape[0] for t in tiles)
    w = max(t.shape[1] for t in tiles)
    cols = min(4, len(tiles))
    rows = -(-len(tiles) // cols)
    grid = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for i, t in enumerate(tiles):
        r, c = divmod(i, cols)
        grid[r * h : r * h + t.shape[0], c * w : c * w + t.shape[1]] = t
    cv2.imwrite(str(path), grid)
    return path
