"""Issue 21's list of real-world effects, checked against the profiles: every field is set in
every shipped profile but ideal (webcam, harsh, daylight, ...) with the figure it comes from
beside or above it, and the effects no other test looks at (vignetting, row noise, the
auto-exposure's slow drift, the tinted second light) do what their fields say."""

from __future__ import annotations

import math
from dataclasses import fields

import cv2
import numpy as np
import pytest

from nad.sim.realism import CameraEffects, CameraRealism
from nad.sim.realism.lighting import Lighting
from nad.sim.realism.spec import PROFILE_DIR, SECTIONS, LightingRealism, available_profiles


def _documented(text: str) -> dict[str, dict[str, bool]]:
    """section -> field -> whether a comment states its figure: on its line, or in the comment
    block (or commented line) that opens the run of fields it belongs to."""
    out: dict[str, dict[str, bool]] = {}
    section, covered = "", False
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("["):
            covered = False
            if stripped.startswith("["):
                section = stripped.strip("[]")
            continue
        if stripped.startswith("#"):
            covered = True
            continue
        key = stripped.split("=")[0].strip()
        has = "#" in stripped or covered
        covered = has
        out.setdefault(section, {})[key] = has
    return out


def test_a_field_without_a_comment_is_found():
    got = _documented("[camera]\n# a lens\nvignetting = 0.1\nblur_sigma = 1.0\n\nexposure = 1.0\n")
    assert got == {"camera": {"vignetting": True, "blur_sigma": True, "exposure": False}}


@pytest.mark.parametrize("profile", [p for p in available_profiles() if p != "ideal"])
def test_every_field_is_set_with_the_figure_it_comes_from(profile):
    found = _documented((PROFILE_DIR / f"{profile}.toml").read_text())
    for name, cls in SECTIONS.items():
        for f in fields(cls):
            assert f.name in found.get(name, {}), f"{profile}: {name}.{f.name} is not set"
            assert found[name][f.name], f"{profile}: {name}.{f.name} has no source comment"


def test_vignetting_darkens_the_corners_by_its_share():
    image = np.full((61, 81, 3), 200, np.uint8)
    out = CameraEffects(CameraRealism(vignetting=0.25), seed=0).apply(image)
    assert tuple(out[30, 40]) == (200, 200, 200)  # the centre keeps its light
    assert tuple(out[0, 0]) == (150, 150, 150)  # a corner loses a quarter
    assert out[30, 0, 0] > out[0, 0, 0]  # falling off with the radius


def test_row_noise_shifts_whole_rows():
    image = np.full((40, 30, 3), 100, np.uint8)
    out = CameraEffects(CameraRealism(row_noise=4.0), seed=3).apply(image).astype(float)
    assert np.all(out.std(axis=(1, 2)) == 0)  # one offset per row
    assert 2.0 < out.mean(axis=(1, 2)).std() < 6.0  # ~4 levels between rows


def test_auto_exposure_drifts_slowly_seeded_and_around_the_drawn_exposure():
    spec = CameraRealism(exposure=1.1, exposure_drift=0.05, exposure_tau=1.5)
    image = np.full((4, 4, 3), 100, np.uint8)

    def gains(seed: int) -> list[float]:
        fx = CameraEffects(spec, seed=seed)
        out = []
        for _ in range(2000):  # 90 s of 45 ms frames
            fx.apply(image, dt=0.045)
            out.append(fx.gain)
        return out

    a = gains(7)
    assert a == gains(7) and a != gains(8)
    log = np.log(np.array(a) / 1.1)
    assert 0.02 < log.std() < 0.09  # wanders by ~5 %
    assert abs(log.mean()) < 0.05  # around the drawn exposure
    # slowly: from frame to frame it keeps exp(-dt / tau) = 0.97 of its deviation, over
    # tau (33 frames) about exp(-1)
    x = log - log.mean()
    lag = lambda n: float((x[:-n] * x[n:]).mean() / (x * x).mean())  # noqa: E731
    assert lag(1) > 0.93 and 0.2 < lag(33) < 0.6


def test_the_tinted_second_light_colours_the_floor_under_it():
    spec = LightingRealism(
        tint_strength=0.3,
        tint_blue=0.6,
        tint_green=0.9,
        tint_red=1.3,
        tint_x=0.25,
        tint_y=0.5,
        tint_radius=0.2,
    )
    light = Lighting(spec, 0, 1.0, 1.0, (120, 160), (138.6, 138.6, 79.5, 59.5))
    under, far = light.light(np.array([[0.25, 0.5], [1.0, 0.5]]))
    assert under == pytest.approx([1 + 0.3 * 0.6, 1 + 0.3 * 0.9, 1 + 0.3 * 1.3])  # B, G, R
    g = math.exp(-(0.75**2) / (2 * 0.2**2))
    assert far == pytest.approx([1 + 0.3 * 0.6 * g, 1 + 0.3 * 0.9 * g, 1 + 0.3 * 1.3 * g])
    assert under[2] > under[0]  # a tungsten lamp: redder than blue


def test_shading_turn_lights_the_faces_from_another_side_and_zero_is_todays():
    from nad.sim.camera import LIGHT, shading_light

    assert shading_light(0.0) is LIGHT
    turned = shading_light(math.pi)
    assert turned == pytest.approx((-LIGHT[0], -LIGHT[1]))
    today = _task1a_frame("")
    assert np.array_equal(today, _task1a_frame("[realism.lighting]\nshading_turn = 0.0\n"))
    flipped = _task1a_frame("[realism.lighting]\nshading_turn = 3.1416\n")
    changed = np.any(today != flipped, axis=2)
    assert changed.sum() > 50  # the faces of the brick in view change brightness ...
    hsv_a = cv2.cvtColor(today, cv2.COLOR_BGR2HSV)[changed].astype(int)
    hsv_b = cv2.cvtColor(flipped, cv2.COLOR_BGR2HSV)[changed].astype(int)
    coloured = hsv_a[:, 1] > 100  # (a brick's, not the grey walls')
    assert coloured.sum() > 50
    assert np.abs(hsv_a[coloured, 0] - hsv_b[coloured, 0]).max() <= 2  # ... not their hue


def _task1a_frame(realism: str) -> np.ndarray:
    import tomllib

    from nad.sim.scenario import parse_scenario, scenario_path
    from nad.sim.world import World

    text = scenario_path("task1a").read_text() + "\n" + realism
    return World(parse_scenario(tomllib.loads(text), "test.toml")).camera()[0]
