"""The camera panel's "show in turn" step in Debian's chromium: the camera shows plain floor,
then each brick and patch; the user presses Capture at each prompt, then Fit and Save. A frame
showing nothing new is refused, naming the colour, and the step stays. The console's web
server runs in this process (no bus: the test feeds the core's camera as the bus would)."""

from __future__ import annotations

import pytest

from nad.services.vision.config import load_vision_config
from nad.services.vision.marks import FLOOR
from tests.console.calibration_scene import calibration_sheet, console_server, make_showing
from tests.console.live import needs_chromium
from tests.helpers.waits import wait_until

pytestmark = [needs_chromium, pytest.mark.timeout(120)]

STEP_JS = "() => window.nadCalibration.step"


def test_showing_each_colour_in_turn_in_chromium_fits_and_saves(tmp_path):
    scene, names = make_showing()
    folder = tmp_path / "calibration"
    core, server = console_server(folder)
    with calibration_sheet(server) as (page, errors):
        assert "plain floor" in page.inner_text("#calib-show-step")
        assert page.get_attribute("#calib-show-take", "data-color") == FLOOR
        for i, color in enumerate(names):
            if i == 1:  # the floor still in view when red is asked for: refused, named
                page.click("#calib-show-take")
                page.wait_for_selector("#calib-error:not([hidden])")
                assert "'red'" in page.inner_text("#calib-error")
                assert page.evaluate(STEP_JS) == 1
            core.on_image(scene.message(i))
            assert page.get_attribute("#calib-show-take", "data-color") == color
            page.click("#calib-show-take")
            wait_until(lambda n=i + 1: page.evaluate(STEP_JS) == n, 10, f"{color} captured")
        assert page.locator("#calib-show-done li").count() == len(names)
        assert "press Fit" in page.inner_text("#calib-show-step")
        kept = {m["color"] for m in server.calibration.state()["marks"]}
        assert kept == set(names)
        page.click("#calib-fit")
        page.wait_for_selector("#calib-result:not([hidden])", timeout=30_000)
        assert "floor pixels taken for a colour" in page.inner_text("#calib-result")
        assert page.locator("#calib-masks .calib-mask-row").count() == len(names) - 1
        page.fill("#calib-save-name", "shown.toml")
        page.click("#calib-save")
        page.wait_for_selector("#calib-saved:not([hidden])")
        assert load_vision_config(folder.resolve() / "shown.toml").constancy.enabled
        assert not errors, errors
