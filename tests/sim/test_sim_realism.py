"""Realism profiles: loading and validation, the ideal profile is today's world bit for bit,
draws are seeded and independent per effect, and every effect does what it says."""

from __future__ import annotations

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from nad.sim.realism import (
    IDEAL,
    CameraEffects,
    CameraRealism,
    Realism,
    RealismError,
    available_profiles,
    load_realism,
    parse_realism,
)
from nad.sim.scenario import ScenarioError, parse_scenario, scenario_path
from nad.sim.world import Commands, World
from tests.sim.sim_testkit import readings, scripted_ticks

SCRIPT = [
    (Commands(0.06, 0.08, arm=0.0), 30),
    (Commands(-0.05, 0.05), 15),
    (Commands(0.1, 0.1, arm=1.0), 30),
    (Commands(0.0, 0.0, gripper="close"), 10),
]


def _run(world: World):
    log, frames = [], []
    for _ in scripted_ticks(world, SCRIPT):
        log.append(readings(world))
        f = world.camera_frame()
        frames.append((f.image, f.taken_ns, f.fate))
    return log, frames


def _same(a, b) -> bool:
    (log_a, frames_a), (log_b, frames_b) = a, b
    return log_a == log_b and all(
        np.array_equal(x[0], y[0]) and x[1:] == y[1:]
        for x, y in zip(frames_a, frames_b, strict=True)
    )


def _scenario_with(realism_toml: str):
    text = scenario_path("task2a").read_text() + "\n" + realism_toml
    return parse_scenario(tomllib.loads(text), "test.toml")


def test_the_shipped_profiles_load_and_ideal_is_the_default():
    assert {"ideal", "webcam", "harsh"} <= set(available_profiles())
    assert load_realism("ideal") == replace(IDEAL, profile="ideal")
    assert load_realism("ideal").is_ideal()
    for name in ("webcam", "harsh"):
        r = load_realism(name)
        assert not r.is_ideal() and not r.drawn  # ranges, drawn per run
        assert r.draw(3).drawn


def test_the_ideal_profile_is_the_world_without_realism_bit_for_bit():
    assert _same(
        _run(World.from_scenario("task2a")), _run(World.from_scenario("task2a", realism="ideal"))
    )


def test_a_webcam_world_is_deterministic_and_differs_from_the_ideal_one():
    a, b = (
        _run(World.from_scenario("task2a", "webcam")),
        _run(World.from_scenario("task2a", "webcam")),
    )
    assert _same(a, b)
    assert not _same(a, _run(World.from_scenario("task2a")))


def test_errors_name_the_field():
    with pytest.raises(ScenarioError, match=r"realism\.camera\.noise_sigma: must be >= 0, got -1"):
        _scenario_with("[realism.camera]\nnoise_sigma = -1\n")
    with pytest.raises(
        RealismError, match=r"realism\.camera\.nosie_sigma: unknown field; allowed: exposure"
    ):
        parse_realism({"camera": {"nosie_sigma": 1}})
    with pytest.raises(RealismError, match=r"realism\.link\.delay: must be an integer"):
        parse_realism({"link": {"delay": 1.5}})
    with pytest.raises(
        RealismError, match=r"realism\.camera\.exposure: a range must be \[lo, hi\] with lo <= hi"
    ):
        parse_realism({"camera": {"exposure": [1.2, 0.8]}})
    with pytest.raises(
        RealismError,
        match=r"realism\.ir\.sensor_gain: a list must be a range \[lo, hi\], or a "
        r"list of 8 values",
    ):
        parse_realism({"ir": {"sensor_gain": [1, 1, 1]}})
    with pytest.raises(
        RealismError, match=r"realism\.optics: unknown field; allowed: profile, camera"
    ):
        parse_realism({"optics": {}})
    with pytest.raises(
        RealismError, match=r"cannot read realism profile .*shipped profiles: .*webcam"
    ):
        parse_realism({"profile": "no-such-profile"})


def test_a_scenario_names_a_profile_and_overrides_fields():
    s = _scenario_with('[realism]\nprofile = "webcam"\n[realism.camera]\nnoise_sigma = 3.0\n')
    webcam = load_realism("webcam")
    assert s.realism.profile == "webcam"
    assert s.realism.camera.noise_sigma == 3.0
    assert s.realism.camera.exposure == webcam.camera.exposure
    assert s.realism.ir == webcam.ir
    assert World(s).realism.camera.noise_sigma == 3.0


def test_drawing_is_seeded_and_each_field_has_its_own_stream():
    webcam = load_realism("webcam")
    assert webcam.draw(5) == webcam.draw(5)
    assert webcam.draw(5).camera.exposure != webcam.draw(6).camera.exposure
    lo, hi = webcam.camera.exposure
    assert lo <= webcam.draw(5).camera.exposure <= hi
    # a changed range of one field leaves every other drawn value alone
    other = replace(webcam, camera=replace(webcam.camera, blur_sigma=(0.0, 3.0))).draw(5)
    drawn = webcam.draw(5)
    assert other.camera.blur_sigma != drawn.camera.blur_sigma
    assert replace(other.camera, blur_sigma=drawn.camera.blur_sigma) == drawn.camera
    assert other.ir == drawn.ir
    assert len(drawn.ir.sensor_gain) == 8 and len(set(drawn.ir.sensor_gain)) == 8
    assert drawn.draw(99) == drawn  # drawn values are fixed


def test_a_drawn_realism_written_as_toml_reads_back_the_same():
    drawn = load_realism("harsh").draw(11)
    back = parse_realism(tomllib.loads(drawn.toml("drawn for a test"))["realism"])
    assert back == drawn and back.profile == "harsh"


def test_one_camera_effect_does_not_change_anothers_random_stream():
    image = np.full((40, 50, 3), 120, np.uint8)
    noisy = CameraEffects(CameraRealism(noise_sigma=6.0), seed=4)
    both = CameraEffects(CameraRealism(noise_sigma=6.0, row_noise=2.0, drop_rate=0.3), seed=4)
    a, b = noisy.apply(image), both.apply(image)
    rows = b.astype(float) - a.astype(float)
    assert rows.std() > 0.5  # the row noise is there ...
    assert np.allclose(rows.std(axis=(1, 2)), 0, atol=1.0)  # ... constant along each row


def test_the_ideal_camera_returns_the_frame_untouched():
    image = np.random.default_rng(0).integers(0, 255, (12, 16, 3), dtype=np.uint8)
    fx = CameraEffects(CameraRealism(), seed=1)
    assert fx.apply(image) is image and fx.deliver() == "fresh"


def test_exposure_white_balance_and_noise_act_on_the_image():
    image = np.full((60, 80, 3), 100, np.uint8)
    out = CameraEffects(CameraRealism(exposure=1.2, wb_red=1.1, wb_blue=0.9), seed=0).apply(image)
    assert tuple(out[30, 40]) == (108, 120, 132)
    noisy = CameraEffects(CameraRealism(noise_sigma=8.0), seed=0).apply(image)
    assert 7.0 < noisy.astype(float).std() < 9.0
    jpeg = CameraEffects(CameraRealism(noise_sigma=8.0, jpeg_quality=50), seed=0).apply(image)
    assert jpeg.astype(float).std() < noisy.astype(float).std()  # JPEG smooths the noise


def test_motion_blur_needs_turning():
    image = np.zeros((20, 40, 3), np.uint8)
    image[:, 20:] = 200
    fx = CameraEffects(CameraRealism(exposure_time=0.05), seed=0, fx=138.6)
    assert np.array_equal(fx.apply(image, omega=0.0), image)
    blurred = fx.apply(image, omega=2.0)  # 2 rad/s * 50 ms * 139 px = 14 px of smear
    assert 0 < blurred[10, 15, 0] < 200 and 0 < blurred[10, 24, 0] < 200


def test_dropped_and_late_frames_carry_the_time_they_were_taken():
    s = _scenario_with("[realism.camera]\ndrop_rate = 0.3\nlate_rate = 0.3\n")
    w = World(s)
    fates = []
    for _ in range(60):
        f = w.camera_frame()
        assert f.taken_ns <= w.time_ns
        assert (f.taken_ns == w.time_ns) == (f.fate == "fresh" or w.steps == 0)
        fates.append(f.fate)
        w.step(Commands(-0.1, 0.1), 0.045)
    assert {"fresh", "late", "dropped"} <= set(fates)


def test_the_link_delays_commands_by_whole_ticks():
    w = World(_scenario_with("[realism.link]\ndelay = 2\n"))
    go = Commands(0.1, 0.1)
    w.step(go, 0.045)
    w.step(go, 0.045)
    assert w.robot.command == (0.0, 0.0)  # sent twice, not yet arrived
    w.step(go, 0.045)
    assert w.robot.command == (0.1, 0.1)


def test_motor_lag_slows_the_wheels_response():
    ideal, lagged = (
        World.from_scenario("task2a"),
        World(_scenario_with("[realism.wheels]\nmotor_lag = 0.1\n")),
    )
    for w in (ideal, lagged):
        w.step(Commands(0.2, 0.2), 0.045)
    assert 0 < lagged.odometry().v < 0.8 * ideal.odometry().v


def test_slip_moves_the_robot_less_than_its_encoders_count():
    w = World(_scenario_with("[realism.wheels]\nslip = 0.1\nslip_noise = 0.02\n"))
    start = w.robot_pose()
    for _ in range(40):
        w.step(Commands(0.05, 0.05), 0.045)
    moved = np.hypot(w.robot_pose().x - start.x, w.robot_pose().y - start.y)
    counted = np.hypot(w.odometry().x, w.odometry().y)
    assert 0.8 * counted < moved < 0.95 * counted


def test_dark_surfaces_reflect_less_ir():
    text = scenario_path("task2a").read_text()
    data = tomllib.loads(text)
    robot = data["robot"]
    # a blue brick 3 cm in front of the front sensors
    data["bricks"] = [{"name": "b", "color": "blue", "x": robot["x"] + 0.065, "y": robot["y"]}]
    data["robot"]["theta"] = 0.0
    data["robot"]["arm"] = 0.0
    data["obstacles"] = []
    ideal = World(parse_scenario(data, "a.toml"))
    dark = World(parse_scenario({**data, "realism": {"ir": {"reflect_blue": 0.3}}}, "b.toml"))
    front_ideal, front_dark = ideal.proximity()[0][2], dark.proximity()[0][2]
    assert front_ideal > 300 and front_dark < 0.5 * front_ideal


def test_per_sensor_gain_and_ambient_shift_the_readings():
    r = Realism(ir=replace(IDEAL.ir, ambient=30.0, sensor_offset=(0, 0, 0, 0, 0, 0, 0, 100)))
    ideal, shifted = World.from_scenario("task2a"), World.from_scenario("task2a", r)
    a, b = ideal.proximity()[0], shifted.proximity()[0]
    assert [y - x for x, y in zip(a, b, strict=True)] == [30] * 7 + [130]


def test_light_gradient_texture_and_stains_make_the_floor_uneven():
    lit = World(
        _scenario_with(
            "[realism.lighting]\ngradient = 0.3\nfloor_texture = 0.1\nstains = 4\n"
            "stain_darkness = 0.3\n"
        )
    )
    ideal = World.from_scenario("task2a")
    a, b = ideal.camera()[0], lit.camera()[0]
    floor = (a == (160, 165, 168)).all(axis=2)
    assert floor.sum() > 1000
    assert a[floor][:, 1].std() == 0  # one flat grey in the ideal world
    assert b[floor][:, 1].astype(float).std() > 5


def test_generate_writes_each_arenas_drawn_realism_and_the_same_arena():
    from nad.sim.generate import generate_one

    webcam = load_realism("webcam")
    plain, real = generate_one(4, 1), generate_one(4, 1, realism=webcam)
    assert real.text.startswith(plain.text) and "[realism.camera]" in real.text
    assert replace(real.scenario, realism=IDEAL, source="") == replace(plain.scenario, source="")
    # the file holds exactly what --realism webcam draws for this arena at run time
    assert real.scenario.realism == webcam.draw(plain.scenario.seed)
    assert World(real.scenario).realism == World(plain.scenario, realism="webcam").realism
    assert generate_one(4, 1, realism=load_realism("ideal")).text == plain.text


def test_the_sim_commands_take_a_profile(tmp_path, capsys):
    import cv2

    from nad.tools.nad import main

    assert (
        main(
            [
                "sim",
                "generate",
                "--seed",
                "2",
                "--count",
                "1",
                "--out",
                str(tmp_path / "g"),
                "--realism",
                "harsh",
            ]
        )
        == 0
    )
    written = parse_scenario(
        tomllib.loads((tmp_path / "g" / "gen-2-0000.toml").read_text()), "g.toml"
    )
    assert written.realism.profile == "harsh" and written.realism.drawn
    for name, extra in (("ideal", []), ("harsh", ["--realism", "harsh"])):
        assert (
            main(
                [
                    "sim",
                    "render",
                    "task1a",
                    "--out",
                    str(tmp_path / f"{name}-top.png"),
                    "--camera-out",
                    str(tmp_path / f"{name}.png"),
                    *extra,
                ]
            )
            == 0
        )
    ideal, harsh = (cv2.imread(str(tmp_path / f"{n}.png")) for n in ("ideal", "harsh"))
    assert ideal.shape == harsh.shape and not np.array_equal(ideal, harsh)
    assert (
        main(["sim", "render", "task1a", "--out", str(tmp_path / "x.png"), "--realism", "nope"])
        == 2
    )
    err = capsys.readouterr().err
    assert "cannot read realism profile" in err and "webcam" in err
