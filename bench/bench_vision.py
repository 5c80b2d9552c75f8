"""Vision core throughput at 160x120: frames per second for typical and worst-case frames.

Run: python bench/bench_vision.py [--frames N]
Prints measured frames/s and the ratio to the 3,000 frames/s target, and the selection fields'
cost per frame (with the fields minus without, same frames) against their budget (no asserts).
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
# The selection fields may add this much to a frame: a field per brick colour in view, each
# two Euler sub-steps (~30 us of numpy calls each); 0.3 % of the 45 ms between camera frames.
FIELDS_BUDGET_US = 150.0


def _scene(kind: str) -> np.ndarray:
    """Synthetic 160x120 BGR frames drawn directly in pixels (no test helpers needed)."""
    rng = np.random.default_rng(0)
    image = np.full((120, 160, 3), (128, 126, 124), np.uint8)
    if kind in ("typical", "busy"):
        cv2.rectangle(image, (70, 60), (88, 80), (30, 30, 220), -1)      # red brick
        cv2.rectangle(image, (20, 70), (34, 84), (220, 60, 30), -1)      # blue brick
        cv2.rectangle(image, (0, 0), (159, 30), (160, 235, 235), -1)     # lightyellow patch
    if kind == "busy":
        cv2.rectangle(image, (110, 50), (130, 70), (40, 200, 40), -1)    # green brick
        cv2.rectangle(image, (0, 90), (60, 119), (150, 225, 150), -1)    # lightgreen patch
        cv2.rectangle(image, (100, 90), (159, 119), (235, 200, 150), -1)  # lightblue patch
    noise = rng.normal(0.0, 3.0, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def _fps(core: VisionCore, image: np.ndarray, frames: int) -> float:
    camera = default_camera_model(image.shape[1], image.shape[0])
    core.process(image, camera, "red", "lightyellow", 0)  # warm-up
    start = time.perf_counter()
    for i in range(frames):  # stamped one simulator tick apart, as in a run
        core.process(image, camera, "red", "lightyellow", (i + 1) * 45_000_000)
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3000)
    args = parser.parse_args()
    use_opencv_threads()  # as the vision service runs
    default = VisionConfig.default()
    plain = replace(default, selection=replace(default.selection, enabled=False))
    print(f"opencv {cv2.__version__}, threads {cv2.getNumThreads()}, "
          f"{len(default.colors)} colours, 160x120")
    for kind in ("empty", "typical", "busy"):
        fps = _fps(VisionCore(), _scene(kind), args.frames)
        without = _fps(VisionCore(plain), _scene(kind), args.frames)
        fields_us = 1e6 / fps - 1e6 / without
        print(f"{kind:8s} {fps:8.0f} frames/s   {1e6 / fps:6.1f} us/frame   "
              f"ratio to target {fps / TARGET_FPS:4.2f}   fields {fields_us:6.1f} us/frame, "
              f"budget {FIELDS_BUDGET_US:.0f}, ratio {FIELDS_BUDGET_US / max(fields_us, 1e-3):4.2f}")


if __name__ == "__main__":
    main()
