"""Vision core throughput at 160x120: frames per second for typical and worst-case frames.

Run: python bench/bench_vision.py [--frames N]
Prints frames/s (of CPU time) and the ratio to the 3,000 frames/s target, and the selection fields'
cost per frame (with the fields minus without, same frames, alternating blocks, the fastest of
each) as a share of the frame, against their budget (no asserts).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import cv2
import numpy as np

from nad.services.vision import VisionConfig, VisionCore, default_camera_model
from nad.services.vision.core import use_opencv_threads

TARGET_FPS = 3000.0
# The selection fields may add this share to a frame's cost (a field per brick colour in view,
# two Euler sub-steps a frame). A share, not microseconds: it holds on a loaded shared host too.
FIELDS_BUDGET_SHARE = 0.30
BLOCKS = 8  # with and without the fields alternate; the fastest block of each counts


def _scene(kind: str) -> np.ndarray:
    """Synthetic 160x120 BGR frames drawn directly in pixels (no test helpers needed)."""
    rng = np.random.default_rng(0)
    image = np.full((120, 160, 3), (128, 126, 124), np.uint8)
    if kind in ("typical", "busy"):
        cv2.rectangle(image, (70, 60), (88, 80), (30, 30, 220), -1)  # red brick
        cv2.rectangle(image, (20, 70), (34, 84), (220, 60, 30), -1)  # blue brick
        cv2.rectangle(image, (0, 0), (159, 30), (160, 235, 235), -1)  # lightyellow patch
    if kind == "busy":
        cv2.rectangle(image, (110, 50), (130, 70), (40, 200, 40), -1)  # green brick
        cv2.rectangle(image, (0, 90), (60, 119), (150, 225, 150), -1)  # lightgreen patch
        cv2.rectangle(image, (100, 90), (159, 119), (235, 200, 150), -1)  # lightblue patch
    noise = rng.normal(0.0, 3.0, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def _fps(core: VisionCore, image: np.ndarray, frames: int, start: int = 0) -> float:
    camera = default_camera_model(image.shape[1], image.shape[0])
    core.process(image, camera, "red", "lightyellow", start * 45_000_000)  # warm-up
    # CPU time of this process: on a shared host the wall clock also counts the others' turns
    begin = time.process_time()
    for i in range(frames):  # stamped one simulator tick apart, as in a run
        core.process(image, camera, "red", "lightyellow", (start + i + 1) * 45_000_000)
    return frames / max(time.process_time() - begin, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3000)
    args = parser.parse_args()
    use_opencv_threads()  # as the vision service runs
    default = VisionConfig.default()
    plain = replace(default, selection=replace(default.selection, enabled=False))
    print(
        f"opencv {cv2.__version__}, threads {cv2.getNumThreads()}, "
        f"{len(default.colors)} colours, 160x120"
    )
    for kind in ("empty", "typical", "busy"):
        image, n = _scene(kind), max(1, args.frames // BLOCKS)
        cores = VisionCore(), VisionCore(plain)
        best = [0.0, 0.0]
        for block in range(BLOCKS):  # the same frames, alternately with and without the fields
            for k, core in enumerate(cores):
                best[k] = max(best[k], _fps(core, image, n, block * (n + 1)))
        fps, without = best
        share = max(0.0, 1.0 - fps / without)
        print(
            f"{kind:8s} {fps:8.0f} frames/s   {1e6 / fps:6.1f} us/frame   "
            f"ratio to target {fps / TARGET_FPS:4.2f}   fields {1e6 / fps - 1e6 / without:6.1f} "
            f"us/frame = {100 * share:4.1f} % of a frame, budget {100 * FIELDS_BUDGET_SHARE:.0f} "
            f"%, ratio {FIELDS_BUDGET_SHARE / max(share, 1e-3):4.2f}"
        )


if __name__ == "__main__":
    main()
