"""Calibration in the camera panel, in Debian's chromium: grab frames of the live camera, drag
rectangles naming their colours, fit, see each colour's mask, save; then a twinned colour is
refused by name. The console's web server runs in this process (no bus: the test feeds the
core's camera as the bus would)."""

from __future__ import annotations

import os

import pytest

from nad.services.vision.config import load_vision_config
from tests.console.calibration_scene import calibration_sheet, console_server, make_scene
from tests.console.live import needs_chromium
from tests.helpers.procs import REPO
from tests.helpers.waits import wait_until

pytestmark = [needs_chromium, pytest.mark.timeout(120), pytest.mark.usefixtures("nothing_beside")]
# The docs' picture of the sheet after a fit: taken into docs/ when it is missing or when
# NAD_UPDATE_SCREENSHOT=1 (so that test runs do not keep rewriting a committed file).
SCREENSHOT = REPO / "docs" / "console-calibration.png"
UPDATE = os.environ.get("NAD_UPDATE_SCREENSHOT") == "1" or not SCREENSHOT.exists()

MARKS_JS = "() => window.nadCalibration.state ? window.nadCalibration.state.marks.length : -1"


def _drag(page, rect, width: int) -> None:
    """Drag over the canvas from the rectangle's first pixel to its last, as a user would."""
    box = page.locator("#calib-canvas").bounding_box()
    s = box["width"] / width
    x, y, w, h = rect
    page.mouse.move(box["x"] + (x + 0.5) * s, box["y"] + (y + 0.5) * s)
    page.mouse.down()
    page.mouse.move(box["x"] + (x + w - 0.5) * s, box["y"] + (y + h - 0.5) * s, steps=4)
    page.mouse.up()


def _mark(page, frame: int, color: str, rect, width: int) -> None:
    page.click(f"#calib-frames .thumb[data-index='{frame}']")
    wait_until(
        lambda: page.evaluate("() => (window.nadCalibration.image || {}).key || ''").startswith(
            f"{frame}:"
        ),
        5,
        f"frame {frame} on the canvas",
    )
    page.click(f".calib-color[data-color='{color}']")
    before = page.evaluate(MARKS_JS)
    _drag(page, rect, width)
    wait_until(lambda: page.evaluate(MARKS_JS) == before + 1, 5, f"the {color} mark kept")


def _grab_every_frame(page, core, scene) -> None:
    """The camera shows each of the scene's frames in turn and the user grabs it; grabbing an
    unchanged frame again is said, not kept."""
    for i in range(len(scene.images)):
        core.on_image(scene.message(i))
        page.click("#calib-grab")
        page.wait_for_selector(f"#calib-frames .thumb[data-index='{i}']")
    page.click("#calib-grab")
    page.wait_for_selector("#calib-error:not([hidden])")
    assert "already grabbed" in page.inner_text("#calib-error")


def _check_twins_refused(page, scene, width) -> None:
    # the green brick's rectangle marked once more as lightgreen: refused, naming both
    i, green = next((i, m) for i, ms in scene.marks.items() for m in ms if m.color == "green")
    _mark(page, i, "lightgreen", green.rect, width)
    assert "fit again" in page.inner_text("#calib-result")  # the shown fit is stale now
    page.click("#calib-fit")
    page.wait_for_selector("#calib-refusal:not([hidden])", timeout=30_000)
    text = page.inner_text("#calib-refusal")
    assert "cannot separate" in text and "green" in text and "lightgreen" in text
    assert sorted(page.get_attribute("#calib-refusal", "data-colors").split(",")) == [
        "green",
        "lightgreen",
    ]
    assert page.locator("#calib-masks img").count() == 0


def test_marking_rectangles_in_chromium_fits_shows_masks_saves_and_refuses_twins(tmp_path):
    scene = make_scene()
    folder = tmp_path / "calibration"
    core, server = console_server(folder)
    with calibration_sheet(server) as (page, errors):
        _grab_every_frame(page, core, scene)

        width = scene.images[0].shape[1]
        expected = []
        for i, ms in scene.marks.items():
            for m in ms:
                _mark(page, i, m.color, m.rect, width)
                expected.append({"frame": i, "color": m.color, "rect": list(m.rect)})
        kept = [
            {k: m[k] for k in ("frame", "color", "rect")}
            for m in server.calibration.state()["marks"]
        ]
        assert kept == expected  # the drags gave exactly the rectangles meant

        page.click("#calib-fit")
        page.wait_for_selector("#calib-result:not([hidden])", timeout=30_000)
        assert "floor pixels taken for a colour" in page.inner_text("#calib-result")
        rows = page.locator("#calib-masks .calib-mask-row")
        assert rows.count() == 6
        wait_until(
            lambda: page.evaluate("""() => [...document.querySelectorAll('#calib-masks img')]
            .every(i => i.complete && i.naturalWidth === 160)"""),
            10,
            "every mask picture loaded",
        )
        assert page.locator("#calib-masks img").count() == 6 * len(scene.images)

        if UPDATE:
            page.screenshot(path=str(SCREENSHOT))
        page.fill("#calib-save-name", "camera.toml")
        page.click("#calib-save")
        page.wait_for_selector("#calib-saved:not([hidden])")
        saved = folder.resolve() / "camera.toml"
        assert f"nad-vision --config {saved}" in page.inner_text("#calib-saved")
        assert load_vision_config(saved).constancy.enabled

        _check_twins_refused(page, scene, width)
        assert not errors, errors
