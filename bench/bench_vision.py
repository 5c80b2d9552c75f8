"""Vision core throughput at 160x120: frames per second for typical and worst-case frames.

Run: python bench/bench_vision.py [--frames N]
Prints frames/s (of CPU time) and the ratio to the 3,000 frames/s target, and the selection fields'
cost per frame (with the fields minus without, same frames, alternating blocks, the fastest of
each) as a share of the frame, against their budget (no asserts).

    python bench/bench_vision.py --recorded 3    # the frames of 3 evaluation runs, replayed

``--recorded N`` records every frame vision gets in deliver runs of the first N arenas of
bench/arenas (in-process, as ``nad eval`` runs them), then replays them through a fresh core per
run: this thread's CPU per frame, back to back (caches warm) and with 16 MB written between
frames (what the renderer, physics and motion do to the caches between two frames of a run),
the fastest of 3 passes each. In a run a frame costs about what the second figure says.
"""

from __future__ import annotations

import argparse
import math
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


def _record(arenas: int) -> list[list[tuple]]:
    """Per deliver run of the first ``arenas`` arenas, every call of VisionCore.process."""
    from pathlib import Path

    from nad.tools.evaluation.batch import expand_scenarios
    from nad.tools.evaluation.runner import run_one

    runs: list[list[tuple]] = []
    process = VisionCore.process

    def recording(self, image, *args):
        runs[-1].append((image.copy(), *args))
        return process(self, image, *args)

    folder = Path(__file__).resolve().parent / "arenas"
    VisionCore.process = recording  # type: ignore[method-assign]
    try:
        for scenario in expand_scenarios([str(folder)])[:arenas]:
            runs.append([])
            run_one(scenario, "deliver")
    finally:
        VisionCore.process = process  # type: ignore[method-assign]
    return runs


def replay(arenas: int) -> None:
    runs = _record(arenas)
    frames = sum(len(r) for r in runs)
    junk = np.ones(16 * 1024 * 1024 // 8)
    for label, evict in (("back to back", False), ("16 MB written between frames", True)):
        best = math.inf
        for _ in range(3):
            spent = 0.0
            for calls in runs:
                core = VisionCore()
                for call in calls:
                    if evict:
                        junk += 1.0
                    t = time.thread_time()
                    core.process(*call)
                    spent += time.thread_time() - t
            best = min(best, spent)
        print(
            f"{frames} recorded frames of {len(runs)} runs, {label}: {1e6 * best / frames:6.1f} us/frame"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3000)
    parser.add_argument(
        "--recorded",
        type=int,
        metavar="N",
        help="only: replay the frames of N evaluation runs (see the module's help)",
    )
    args = parser.parse_args()
    use_opencv_threads()  # as the vision service runs
    if args.recorded:
        replay(args.recorded)
        return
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
