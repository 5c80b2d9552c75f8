"""Colour segmentation: hue wrap, blob removal, distractors, roles, absent colours, bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.bus_schemas import CameraImage, Header, Time
from nad.services.vision import (
    VisionConfig,
    VisionConfigError,
    VisionCore,
    debug_image,
    default_camera_model,
    image_from_message,
    load_vision_config,
)
from tests.helpers.config_errors import assert_each_refused
from tests.vision.synthetic_camera import (
    BLUE,
    GREEN,
    LIGHTBLUE,
    LIGHTGREEN,
    LIGHTYELLOW,
    RED,
    Box,
    rectangle,
    render,
)

CAMERA = default_camera_model()


def _by_color(detections):
    return {d.color: d for d in detections}


def _hue(bgr) -> int:
    return int(cv2.cvtColor(np.uint8([[bgr]]), cv2.COLOR_BGR2HSV)[0, 0, 0])


def test_each_default_colour_is_found_with_its_kind():
    scene = [
        Box(0.12, 0.05, 0.025, RED),
        Box(0.12, 0.0, 0.025, GREEN),
        Box(0.12, -0.05, 0.025, BLUE),
        rectangle(0.20, 0.07, 0.05, 0.05, LIGHTGREEN),
        rectangle(0.20, 0.0, 0.05, 0.05, LIGHTBLUE),
        rectangle(0.20, -0.07, 0.05, 0.05, LIGHTYELLOW),
    ]
    found = _by_color(VisionCore().process(render(CAMERA, scene, noise=2.0), CAMERA))
    assert all(d.visible for d in found.values()), found
    assert {c for c, d in found.items() if d.kind == "object"} == {"red", "green", "blue"}
    assert {c for c, d in found.items() if d.kind == "ground"} == {
        "lightgreen",
        "lightblue",
        "lightyellow",
    }
    # Left to right in the image is decreasing angle.
    assert found["red"].angle > found["green"].angle > found["blue"].angle


def test_absent_colours_are_not_visible():
    found = _by_color(VisionCore().process(render(CAMERA, [Box(0.12, 0, 0.025, RED)]), CAMERA))
    assert found["red"].visible
    for color in ("green", "blue", "lightgreen", "lightblue", "lightyellow"):
        assert not found[color].visible
        assert found[color].bottom_row == -1 and found[color].distance == 0.0


def test_red_wraps_around_hue_zero():
    below, above = (20, 40, 220), (45, 20, 220)  # hue just above 0 and just below 180
    assert _hue(below) < 10 and _hue(above) > 170
    box = Box(0.14, 0.0, 0.025, below, side_bgr=above)
    core = VisionCore()
    red = _by_color(core.process(render(CAMERA, [box]), CAMERA))["red"]
    top_only = _by_color(
        core.process(
            render(CAMERA, [Box(0.14, 0.0, 0.025, below, side_bgr=(128, 126, 124))]), CAMERA
        )
    )
    # Both halves of the wrapped hue range belong to the one region: larger than the top alone,
    # and its lower edge is the front face's bottom (as low as the front face reaches).
    assert red.visible and top_only["red"].visible
    assert red.area > 1.5 * top_only["red"].area
    assert red.bottom_row > top_only["red"].bottom_row


def test_small_blobs_and_specks_are_removed():
    image = render(CAMERA, [])
    rng = np.random.default_rng(3)
    for v, u in rng.integers(0, [118, 158], size=(40, 2)):
        image[v : v + 2, u : u + 1] = RED  # 2x1 specks
    image[10:13, 10:13] = RED  # a 3x3 blob, under min_area_px
    found = _by_color(VisionCore().process(image, CAMERA))
    assert not found["red"].visible
    # A real brick among the specks is found and the specks do not shift it.
    brick = Box(0.15, -0.02, 0.025, RED)
    clean = _by_color(VisionCore().process(render(CAMERA, [brick]), CAMERA))["red"]
    noisy = render(CAMERA, [brick])
    noisy[image == np.array(RED, np.uint8)] = image[image == np.array(RED, np.uint8)]
    specked = _by_color(VisionCore().process(noisy, CAMERA))["red"]
    assert specked.visible
    assert specked.angle == pytest.approx(clean.angle, abs=0.01)
    assert specked.distance == pytest.approx(clean.distance, abs=0.003)


def test_largest_region_wins():
    scene = [Box(0.10, 0.05, 0.025, RED), Box(0.22, -0.03, 0.025, RED)]
    det = _by_color(VisionCore().process(render(CAMERA, scene), CAMERA))["red"]
    assert det.angle > 0 and det.distance < 0.12  # the near, larger one


def test_distractor_of_another_colour_does_not_change_the_target():
    target = Box(0.15, 0.01, 0.025, RED)
    core = VisionCore()
    alone = _by_color(core.process(render(CAMERA, [target]), CAMERA, "red"))["red"]
    scene = [target, Box(0.13, -0.035, 0.025, BLUE), rectangle(0.2, 0.0, 0.1, 0.2, LIGHTGREEN)]
    crowded = _by_color(core.process(render(CAMERA, scene), CAMERA, "red", "lightgreen"))
    assert crowded["blue"].visible and crowded["lightgreen"].visible
    assert crowded["red"] == alone
    assert crowded["red"].role == "target" and crowded["lightgreen"].role == "ground"
    assert crowded["blue"].role == "none"


def test_brick_on_a_patch_of_the_same_hue_stays_apart():
    scene = [rectangle(0.08, 0.0, 0.25, 0.25, LIGHTGREEN), Box(0.16, 0.0, 0.025, GREEN)]
    found = _by_color(VisionCore().process(render(CAMERA, scene), CAMERA, "green", "lightgreen"))
    assert found["green"].visible and found["lightgreen"].visible
    assert found["green"].area < 0.1 < found["lightgreen"].area
    assert found["lightgreen"].distance < found["green"].distance


def test_bad_image_raises_clear_error():
    core = VisionCore()
    with pytest.raises(ValueError, match="HxWx3 uint8"):
        core.process(np.zeros((120, 160), np.uint8), CAMERA)
    with pytest.raises(ValueError, match="float64"):
        core.process(np.zeros((120, 160, 3)), CAMERA)


def _message(image: np.ndarray, encoding="bgr8", step=None, data=None) -> CameraImage:
    h, w = image.shape[:2]
    return CameraImage(
        header=Header(stamp=0, seq=0, source="test"),
        timestamp=Time(0, 0),
        frame_id="camera",
        width=w,
        height=h,
        encoding=encoding,
        step=step or image.strides[0],
        data=image.tobytes() if data is None else data,
        camera=CAMERA,
    )


def test_image_from_message_round_trips_and_rejects_bad_sizes():
    image = render(CAMERA, [Box(0.12, 0.0, 0.025, RED)])
    assert np.array_equal(image_from_message(_message(image)), image)
    rgb = image[:, :, ::-1].copy()
    assert np.array_equal(image_from_message(_message(rgb, "rgb8")), image)
    padded = np.zeros((120, 164, 3), np.uint8)
    padded[:, :160] = image
    msg = _message(image, step=164 * 3, data=padded.tobytes())
    assert np.array_equal(image_from_message(msg), image)
    with pytest.raises(ValueError, match="need 57600"):
        image_from_message(_message(image, data=b"\0" * 100))


def test_debug_image_draws_on_a_copy():
    image = render(CAMERA, [Box(0.12, 0.0, 0.025, RED), rectangle(0.2, 0, 0.1, 0.1, LIGHTBLUE)])
    before = image.copy()
    out = debug_image(VisionCore(), image, CAMERA, "red", "lightblue", scale=3)
    assert out.shape == (360, 480, 3)
    assert np.array_equal(image, before)
    assert not np.array_equal(
        out, cv2.resize(image, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
    )


def test_each_colour_is_drawn_in_an_ink_its_own_thresholds_take_for_it():
    from nad.services.vision.debug import WHITE, ink

    for spec in VisionConfig.default().colors:
        h, s, v = (int(x) for x in cv2.cvtColor(np.uint8([[ink(spec)]]), cv2.COLOR_BGR2HSV)[0, 0])
        low, high = spec.hue
        assert (low <= h or h <= high) if spec.wraps else low <= h <= high, spec.name
        assert spec.saturation[0] <= s <= spec.saturation[1], spec.name
        assert spec.value[0] <= v <= spec.value[1], spec.name
    assert ink(None) == WHITE


def test_config_overrides_and_errors(tmp_path):
    path = tmp_path / "vision.toml"
    path.write_text("[segmentation]\nmin_area_px = 400\n[colors.red]\nsaturation = [200, 255]\n")
    config = load_vision_config(path)
    assert config.min_area_px == 400 and config.color("red").saturation == (200, 255)
    assert config.color("red").hue == VisionConfig.default().color("red").hue
    # A big min_area_px hides a small far brick.
    image = render(CAMERA, [Box(0.25, 0.0, 0.025, RED)])
    assert _by_color(VisionCore().process(image, CAMERA))["red"].visible
    assert not _by_color(VisionCore(config).process(image, CAMERA))["red"].visible

    bad = {
        "[colors.red]\nhue = [170, 300]\n": r"colors\.red\.hue.*0\.\.179",
        '[colors.red]\nkind = "brick"\n': r"colors\.red\.kind.*object",
        "[colors.red]\nsaturation = [200, 100]\n": r"colors\.red\.saturation",
        '[colors.purple]\nkind = "object"\n': r"colors\.purple.*lacks hue",
        "[segmentation]\nmin_area = 3\n": r"unknown field 'segmentation\.min_area'",
        "[segmentation]\nopen_kernel = -1\n": r"segmentation\.open_kernel",
        "colours = 1\n": r"unknown field 'colours'",
        "not toml [": r"not valid TOML",
    }
    assert_each_refused(path, load_vision_config, VisionConfigError, bad)
    with pytest.raises(VisionConfigError, match="cannot read"):
        load_vision_config(tmp_path / "missing.toml")
