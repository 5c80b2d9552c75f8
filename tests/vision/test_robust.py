"""Vision on frames of a real camera: colour constancy against the floor, the noise gate and
what it switches on (median filter, local balance, rim suppression), clipped pixels, filtering
over time, and their configuration. Frames are the simulator's renders, perturbed here."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from nad.services.vision.config import VisionConfig, VisionConfigError
from nad.services.vision.constancy import ConstancyConfig, FloorBalance, apply_gains, log_chroma
from nad.services.vision.core import VisionCore
from nad.services.vision.temporal import Persistence, TemporalConfig
from nad.sim.colors import BGR
from nad.sim.world import World

FLOOR = np.array(BGR["floor"], np.uint8)


@pytest.fixture(scope="module")
def frame():
    image, _ = World.from_scenario("task1a").camera()
    return image


def _cast(
    image: np.ndarray, bgr_gains, exposure: float = 1.0, noise: float = 0.0, seed: int = 0
) -> np.ndarray:
    x = image.astype(np.float32) * np.array(bgr_gains, np.float32) * exposure
    if noise:
        x += np.random.default_rng(seed).normal(0, noise, x.shape).astype(np.float32)
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def _floor_taken(core: VisionCore, ideal: np.ndarray, image: np.ndarray) -> float:
    core.regions(image, keep_masks=True)
    floor = np.all(ideal == FLOOR, axis=2)
    taken = np.zeros(floor.shape, bool)
    for mask in core.last_masks.values():
        taken |= mask > 0
    return float((taken & floor).sum() / floor.sum())


def _without_robustness() -> VisionConfig:
    c = VisionConfig.default()
    return dataclasses.replace(
        c,
        constancy=dataclasses.replace(c.constancy, enabled=False),
        denoise=dataclasses.replace(c.denoise, enabled=False),
    )


def test_ideal_frames_pass_unchanged(frame):
    core = VisionCore()
    for _ in range(3):
        assert core.prepare(frame) is frame  # no balance, no filter: the very same array
    assert core.balance.gains is None and core.noise.sigma == 0.0 and not core.noisy
    assert core.noise.flat > 0.8 and not core.camera


def test_a_bluish_cast_no_longer_turns_the_floor_light_blue(frame):
    blue = _cast(frame, (1.18, 1.0, 0.82))
    assert _floor_taken(VisionCore(_without_robustness()), frame, blue) > 0.5
    core = VisionCore()
    assert _floor_taken(core, frame, blue) == 0.0
    # the balanced floor has the reference floor's chromaticity again (within 2 %)
    fixed = core.prepare(blue, update=False)
    floor = np.all(frame == FLOOR, axis=2)
    got = log_chroma(np.median(fixed[floor], axis=0)[None])
    want = log_chroma(FLOOR[None].astype(np.float32))
    assert abs(got[0][0] - want[0][0]) < 0.02 and abs(got[1][0] - want[1][0]) < 0.02
    regions = core.regions(blue)
    assert regions["green"] is not None and regions["lightyellow"] is not None  # task 1A's view


def test_a_patch_filling_the_first_frame_is_not_taken_for_the_floor_for_long():
    """The floor is the largest grey area over time: a frame of nothing but patch moves the
    estimate, the floor frames after it bring it back."""
    balance = FloorBalance(ConstancyConfig())
    patch = np.full((120, 160, 3), BGR["lightblue"], np.uint8)
    floor = np.full((120, 160, 3), BGR["floor"], np.uint8)
    balance.update(patch)
    for _ in range(5):
        balance.update(floor)
    assert balance.gains is None  # back on the floor: no correction at all


def _approach(config: VisionConfig, cast) -> tuple[list[bool], list[float]]:
    """A robot under a strong warm cast (red up 30 %, blue down 20 %) that first sees the
    floor, then drives up to a light blue patch until it fills half of the view: per
    frame of the approach, whether vision sees the patch, and the floor estimate's red cast."""
    core = VisionCore(config)
    floor = np.full((120, 160, 3), BGR["floor"], np.uint8)
    for _ in range(10):
        core.prepare(_cast(floor, cast))
    seen, red_cast = [], []
    for top in range(100, 59, -4):  # the patch's far edge rises to the middle of the view
        view = floor.copy()
        view[top:] = BGR["lightblue"]
        regions = core.regions(_cast(view, cast))
        seen.append(regions["lightblue"] is not None)
        assert core.balance.estimate is not None
        red_cast.append(core.balance.estimate[0] - core.balance.reference[0])
    return seen, red_cast


def test_a_patch_filling_the_view_under_a_strong_cast_is_not_taken_for_the_floor():
    """Under a strong cast a light patch can look nearer the reference floor than the floor
    itself; while the floor is still in view the estimate holds on to it (``hold``), so the
    patch keeps its colour all the way (without the hold it turns grey at a third of the view)."""
    cast = (0.8, 1.0, 1.3)
    seen, red_cast = _approach(VisionConfig.default(), cast)
    assert all(seen)
    assert min(red_cast) > 0.2  # the floor's own cast, log(1.3) = 0.26, all the way
    c = VisionConfig.default()
    loose = dataclasses.replace(c, constancy=dataclasses.replace(c.constancy, hold=0.0))
    seen, red_cast = _approach(loose, cast)
    assert not all(seen) and min(red_cast) < 0.1  # the patch taken for the floor


def _ahead_on_camera_frames(draw) -> dict[str, bool]:
    """Per ground colour in view, ``ahead`` of the last of a few noisy (camera) frames of what
    ``draw(image, strip_row, c0, c1)`` paints on the floor."""
    from nad.services.vision.geometry import default_camera_model

    core = VisionCore()
    camera = default_camera_model(160, 120)
    strip = core._ahead_strip(camera, 120, 160)
    assert strip is not None
    image = np.full((120, 160, 3), BGR["floor"], np.uint8)
    draw(image, *strip)
    dets = []
    for k in range(4):
        dets = core.process(_cast(image, (1, 1, 1), noise=6.0, seed=k), camera)
    assert core.camera
    return {d.color: d.ahead for d in dets if d.visible and d.kind == "ground"}


def test_a_ground_colour_ringed_by_another_is_not_ahead_on_camera_frames():
    """One patch read in two colours (its middle light blue, its rim light green, as a tinted
    light can shift it) shows neither colour's ground ahead: a brick put there may be on the
    wrong patch. A light blue patch of its own, or beside a light green one, still is."""

    def alone(img, row, c0, c1):
        img[row - 25 : row + 10, c0 - 30 : c1 + 30] = BGR["lightblue"]

    def beside(img, row, c0, c1):
        alone(img, row, c0, c1)
        img[row - 25 : row + 10, 2 : c0 - 45] = BGR["lightgreen"]

    def ringed(img, row, c0, c1):
        img[row - 40 :, c0 - 45 : c1 + 45] = BGR["lightgreen"]
        alone(img, row, c0, c1)

    assert _ahead_on_camera_frames(alone) == {"lightblue": True}
    assert _ahead_on_camera_frames(beside) == {"lightblue": True, "lightgreen": False}
    assert _ahead_on_camera_frames(ringed) == {"lightblue": False, "lightgreen": False}


def test_noise_is_estimated_and_switches_on_the_median_filter(frame):
    core = VisionCore()
    for k in range(5):
        core.prepare(_cast(frame, (1, 1, 1), noise=8.0, seed=k))
    assert 6.0 < core.noise.sigma < 10.0 and core.noisy
    regions = core.regions(_cast(frame, (1, 1, 1), noise=8.0, seed=9))
    assert regions["green"] is not None and regions["lightyellow"] is not None


def test_a_blurred_brick_has_no_light_rim_on_camera_frames():
    """Blur mixes a green brick with the grey floor into a light-green ring; on camera frames
    the ring is not a light-green ground."""
    image = np.full((120, 160, 3), BGR["floor"], np.uint8)
    cv2.rectangle(image, (70, 50), (90, 70), BGR["green"], -1)
    blurred = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 1.6)
    rng = np.random.default_rng(1)
    frames = []
    for _ in range(4):  # noise, then MJPG as a webcam sends it (which smooths the noise)
        noisy = np.clip(blurred + rng.normal(0, 6, blurred.shape), 0, 255).astype(np.uint8)
        ok, jpeg = cv2.imencode(".jpg", noisy, [cv2.IMWRITE_JPEG_QUALITY, 60])
        frames.append(cv2.imdecode(jpeg, cv2.IMREAD_COLOR))
    core = VisionCore()
    for f in frames[:-1]:
        core.prepare(f)
    regions = core.regions(frames[-1])
    assert core.camera and regions["green"] is not None and regions["lightgreen"] is None
    no_rims = VisionCore(VisionConfig.from_dict({"denoise": {"rim_px": 0}}))
    for f in frames[:-1]:
        no_rims.prepare(f)
    assert no_rims.regions(frames[-1])["lightgreen"] is not None  # the ring is there


def test_clipped_pixels_get_gains_relative_to_their_clipped_channel():
    gains = np.array([1.3, 1.0, 1.1], np.float32)
    px = np.array([[[255, 187, 180]]], np.uint8)  # an over-exposed light blue, B clipped
    b, g, r = (int(v) for v in apply_gains(px, gains)[0, 0])
    assert (b, g, r) == (255, round(187 / 1.3), round(180 * 1.1 / 1.3))  # still blue-most
    plain = cv2.transform(px, np.diag(gains.astype(np.float64)))[0, 0]
    assert plain[2] > plain[1]  # the plain gains would have made it more red than green
    yellow = np.array([[[165, 255, 255]]], np.uint8)  # over-exposed light yellow: G and R clipped
    b, g, r = (int(v) for v in apply_gains(yellow, np.array([1.26, 1.14, 1.0], np.float32))[0, 0])
    assert g == r == 255 and b == round(165 * 1.26 / 1.14)  # yellow still (it once turned green)
    grey = np.array([[[100, 100, 100]]], np.uint8)  # unclipped pixels: the plain gains
    assert (
        apply_gains(grey, gains) == cv2.transform(grey, np.diag(gains.astype(np.float64)))
    ).all()


def test_persistence_wants_small_regions_twice_in_three_frames():
    p = Persistence(TemporalConfig(enabled=True, appear=2, window=3, confident_area_px=40))
    assert p.update("red", 15) is False  # a small blob, once
    assert p.update("red", 15) is True  # twice in a row
    assert p.update("red", None) is False  # lost: dropped at once
    assert p.update("red", 15) is True  # seen in 2 of the last 3
    assert p.update("blue", 100) is True  # large: at once
    off = Persistence(TemporalConfig(enabled=False))
    assert off.update("red", 13) is True


def test_a_ground_colour_on_camera_frames_must_persist_whatever_its_size():
    """A real camera's ground region is reported once seen in 3 of the last 4 frames, large or
    not (a tinted wall passes a light colour for a frame or two); bricks and the simulator's
    flat frames are not held back."""
    p = Persistence(TemporalConfig())
    assert p.update("lightblue", 5000, camera_ground=True) is False
    assert p.update("lightblue", 5000, camera_ground=True) is False
    assert p.update("lightblue", 5000, camera_ground=True) is True  # 3 of 4
    assert p.update("lightblue", None, camera_ground=True) is False  # lost: dropped at once
    assert p.update("lightblue", 5000, camera_ground=True) is True  # still 3 of the last 4
    assert p.update("lightblue", 5000) is True  # not a camera frame's ground: at once
    assert p.update("blue", 15) is True  # a brick: the filter is off by default
    off = Persistence(TemporalConfig(camera_ground_appear=0))
    assert off.update("lightblue", 50, camera_ground=True) is True


def test_a_ground_seen_for_two_camera_frames_is_not_reported():
    """End to end in the core: on a stream (stamped frames) a patch corner in two noisy frames
    (then gone) is never reported, one that stays is from its third frame; stills and flat
    (ideal) frames are reported at once."""
    image = np.full((120, 160, 3), BGR["floor"], np.uint8)
    cv2.rectangle(image, (90, 85), (150, 119), BGR["lightgreen"], -1)
    rng = np.random.default_rng(5)

    def noisy(img: np.ndarray) -> np.ndarray:
        return np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)

    floor = np.full_like(image, BGR["floor"])
    frame_ns = 45_000_000
    core = VisionCore()
    seen = [
        core.regions(noisy(f), stamp=k * frame_ns)["lightgreen"]
        for k, f in enumerate((floor, floor, image, image, floor))
    ]
    assert core.camera and seen == [None] * 5
    steady = [core.regions(noisy(image), stamp=(5 + k) * frame_ns)["lightgreen"] for k in range(3)]
    assert steady[-1] is not None  # a patch that stays is reported
    still = VisionCore()  # unstamped frames are stills (nad vision check): each as it is
    for _ in range(3):
        still.prepare(noisy(floor))
    assert still.regions(noisy(image))["lightgreen"] is not None and still.camera
    ideal = VisionCore()
    assert ideal.regions(image, stamp=0)["lightgreen"] is not None and not ideal.camera


@pytest.mark.parametrize(
    "data, field",
    [
        ({"constancy": {"max_cast": -1}}, "constancy.max_cast"),
        ({"constancy": {"floor_bgr": [1, 2]}}, "constancy.floor_bgr"),
        ({"denoise": {"kernel": 4}}, "denoise.kernel"),
        ({"denoise": {"blur": 1}}, "denoise.blur"),
        ({"temporal": {"appear": 4, "window": 3}}, "temporal.appear"),
        (
            {"temporal": {"camera_ground_appear": 5, "camera_ground_window": 4}},
            "temporal.camera_ground_appear",
        ),
    ],
)
def test_bad_robustness_fields_are_named(data, field):
    with pytest.raises(VisionConfigError) as err:
        VisionConfig.from_dict(data, "v.toml")
    assert field in str(err.value) and "v.toml" in str(err.value)


def test_robustness_fields_override_the_defaults():
    c = VisionConfig.from_dict(
        {"constancy": {"floor_bgr": [120, 120, 120], "local": False}, "temporal": {"enabled": True}}
    )
    assert c.constancy.floor_bgr == (120, 120, 120) and not c.constancy.local
    assert c.constancy.max_cast == VisionConfig.default().constancy.max_cast
    assert c.temporal.enabled and c.temporal.appear == 2


def test_default_file_and_built_in_defaults_agree():
    from nad.services.vision.constancy import DenoiseConfig

    c = VisionConfig.default()
    assert c.constancy == ConstancyConfig() and c.denoise == DenoiseConfig()
    assert c.temporal == TemporalConfig()


def test_ideal_frames_of_generated_arenas_give_what_thresholds_alone_give():
    """On the simulator's flat renders the robust steps change nothing: every region of every
    frame equals the thresholds-only result (so ideal runs behave as before)."""
    import random

    from nad.tools.evaluation.frames import arena_world, scene_frames

    for index in range(3):
        frames = scene_frames(arena_world(4, index), 25, random.Random(index))
        robust, plain = VisionCore(), VisionCore(_without_robustness())
        for f in frames:
            assert robust.regions(f.ideal) == plain.regions(f.ideal)
        assert not robust.camera and robust.balance.gains is None


def test_a_speck_of_ground_colour_on_camera_frames_is_not_a_patch():
    """Under a tinted light a few floor pixels read as a light ground colour; on camera frames
    a ground region must cover denoise.min_ground_floor_m2 of floor, and a real patch does."""
    from nad.services.vision.geometry import default_camera_model

    image = np.full((120, 160, 3), BGR["floor"], np.uint8)
    cv2.rectangle(image, (20, 100), (32, 107), BGR["lightyellow"], -1)  # a 13x8 px speck
    cv2.rectangle(image, (90, 85), (150, 119), BGR["lightgreen"], -1)  # a patch's corner
    rng = np.random.default_rng(3)
    frames = [
        np.clip(image + rng.normal(0, 6, image.shape), 0, 255).astype(np.uint8) for _ in range(4)
    ]
    model = default_camera_model(160, 120)

    def last(core: VisionCore) -> dict:
        for f in frames[:-1]:
            core.prepare(f)
        return core.regions(frames[-1], camera=model)

    found = last(VisionCore())
    assert found["lightgreen"] is not None and found["lightyellow"] is None
    off = last(VisionCore(VisionConfig.from_dict({"denoise": {"min_ground_floor_m2": 0}})))
    assert off["lightyellow"] is not None  # the speck is there; only the floor rule drops it


def test_an_over_exposed_noisy_frame_is_still_a_camera_frame(frame):
    """Clipped pixels are flat; left out, the rest of an over-exposed frame shows its noise."""
    bright = _cast(frame, (1.0, 1.0, 1.0), exposure=1.55, noise=4.0, seed=4)
    assert np.mean(bright >= 250) > 0.7  # most of it clipped
    core = VisionCore()
    for _ in range(3):
        core.prepare(bright)
    assert core.noisy and core.camera
    white = np.full_like(frame, 255)
    before = core.noise.sigma
    core.prepare(white)  # nothing unclipped: says nothing about the noise
    assert core.noise.sigma == before
