"""A frame that comes again: vision takes over what it computed from the frame alone, and the
detections are those of a core that computes everything anew."""

from __future__ import annotations

from nad.services.vision.core import VisionCore
from nad.sim.world import Commands, World


def _frames() -> list:
    """task 1A's camera as the robot stands, turns and stands again: runs of equal frames."""
    world = World.from_scenario("task1a")
    frames = []
    for left, right in [(0.0, 0.0)] * 3 + [(-0.05, 0.05)] * 4 + [(0.0, 0.0)] * 4:
        world.step(Commands(left=left, right=right), 0.045)
        frames.append(world.camera())
    return frames


def test_repeated_frames_give_the_detections_of_a_core_that_recomputes_them():
    frames = _frames()
    shown = [image.tobytes() for image, _model in frames]
    repeats = sum(shown[k] == shown[k - 1] for k in range(1, len(shown)))
    assert repeats >= 3, "the sequence should hold equal consecutive frames"
    kept, anew = VisionCore(), VisionCore()
    for k, (image, model) in enumerate(frames):
        stamp = k * 45_000_000
        anew._frame, anew._segmented = None, None  # forget the frame before: all computed
        got = kept.process(image, model, "green", "lightblue", stamp)
        want = anew.process(image.copy(), model, "green", "lightblue", stamp)
        assert got == want, f"frame {k}"
    assert kept.balance.estimate == anew.balance.estimate
    assert (kept.noise.sigma, kept.noise.flat) == (anew.noise.sigma, anew.noise.flat)
