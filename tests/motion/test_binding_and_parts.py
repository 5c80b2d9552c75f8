"""Binding table, arm and gripper, ground approach, IR model, configuration and bad input."""

from __future__ import annotations

import math

import msgspec
import pytest

from nad.bus_schemas import Detection, Detections, Proximity
from nad.bus_schemas.perception import (
    AHEAD_DISTANCE as VISION_AHEAD,  # vision's strip, from the centre
)
from nad.services.motion import (
    MotionConfig,
    MotionConfigError,
    MotionCore,
    default_bindings,
    resolve,
)
from nad.services.motion.config import load_motion_config
from nad.services.motion.obstacles import clearance_from_reading, obstacles, repeller_rate
from tests.helpers.config_errors import assert_each_refused
from tests.helpers.messages import seen_ground
from tests.motion.kinematic_world import DT, HEADER, SENSOR_ANGLES, World, behaviors, gripper


def _steps(core, n, **inputs):
    return [core.step(dt=DT, **inputs) for _ in range(n)]


def test_binding_table_drives_arm_set_point():
    core = MotionCore()
    down = _steps(core, 40, behaviors=behaviors("doArmDown"), gripper=gripper(arm=0.0))
    arm = [o.arm for o in down]
    assert all(b > a for a, b in zip(arm, arm[1:], strict=False))  # rises monotonically
    assert arm[0] < 0.25 and arm[-1] > 0.99
    assert down[-1].state.modes == ["arm:down"]
    for label in ("raiseArm", "secureTarget", "freeArm", "doArmUp2"):
        core = MotionCore()
        out = _steps(core, 40, behaviors=behaviors(label), gripper=gripper(arm=1.0))
        assert out[0].arm > 0.75 and out[-1].arm < 0.01, label
    for label in ("lowerArm", "encloseTarget", "dropTarget"):
        out = _steps(MotionCore(), 40, behaviors=behaviors(label), gripper=gripper(arm=0.0))
        assert out[-1].arm > 0.99, label


def test_arm_holds_where_it_is_without_an_arm_neuron():
    core = MotionCore()
    out = _steps(core, 5, behaviors=behaviors("determineRed"), gripper=gripper(arm=0.4))
    assert [o.arm for o in out] == [0.4] * 5
    assert out[-1].gripper == "hold" and out[-1].wheels == (0.0, 0.0)
    assert out[-1].state.modes == []


def test_binding_table_drives_gripper():
    for labels, action in [
        (("openGripper",), "open"),
        (("doHandsSpread",), "open"),
        (("closeGripper",), "close"),
        ((), "hold"),
        (("determineBlue",), "hold"),
        (("openGripper", "closeGripper"), "hold"),
    ]:
        out = MotionCore().step(dt=DT, behaviors=behaviors(*labels))
        assert out.gripper == action, labels


def test_resolve_is_table_driven():
    table = default_bindings()
    modes = resolve(
        [
            "pursueGround",
            "approachGround",
            "avoidObstaclesGround",
            "lowerArm",
            "closeGripper",
            "iFoundTarget",
            "unknownThing",
        ],
        table,
    )
    assert modes.pursue == {"ground"} and modes.approach == {"ground"} and modes.avoid == {"ground"}
    assert modes.explore == frozenset() and modes.arm_attractors == (1.0,)
    assert modes.labels() == [
        "pursue:ground",
        "approach:ground",
        "avoid:ground",
        "arm:down",
        "gripper:close",
    ]
    # A custom table re-binds a label: data, not code.
    custom = MotionConfig.from_dict({"bindings": {"lowerArm": {"mode": "arm_up"}}})
    assert resolve(["lowerArm"], custom.bindings).arm_attractors == (0.0,)
    assert resolve(["pursueTarget"], custom.bindings).pursue == {"target"}


def test_behaviors_none_keeps_the_last_active_set():
    core = MotionCore()
    core.step(dt=DT, behaviors=behaviors("openGripper"))
    assert core.step(dt=DT).gripper == "open"
    assert core.step(dt=DT, behaviors=behaviors()).gripper == "hold"


def _ground_detection(
    edge: float, seen: bool, ahead: bool | None = None, other: Detection | None = None
) -> Detections:
    ahead = edge <= VISION_AHEAD if ahead is None else ahead
    det = Detection(
        color="lightblue",
        kind="ground",
        visible=seen,
        angle=0.0,
        distance=edge if seen else 0.0,
        at_bottom=edge < 0.074,
        ahead=seen and ahead,
        role="ground",
    )
    seen_too = [] if other is None else [other]
    return Detections(
        header=HEADER, image_stamp=0, detections=[det, *seen_too], ground_color="lightblue"
    )


def _drive_to_ground(edge_x: float, ahead=None, ticks: int = 400, other=None):
    """Approach a patch whose near edge crosses the path at edge_x; (k, grasp point inside) at
    the first ground_reached, or None."""
    world = World(brick=None)
    core = MotionCore()
    active = behaviors("pursueGround", "approachGround", target=None, ground="lightblue")
    for k in range(ticks):
        to_edge = edge_x - world.x
        out = core.step(
            dt=DT,
            behaviors=active,
            odometry=world.odometry(),
            detections=_ground_detection(to_edge, True, ahead, other(k) if other else None),
        )
        world.drive(*out.wheels)
        if out.state.ground_reached:
            assert not out.state.target_reached and out.state.target_distance == -1.0
            return k, world.x + 0.060 - edge_x, core
    return None


def test_ground_reached_once_the_grasp_point_is_on_floor_seen_as_ground():
    found = _drive_to_ground(0.30)
    assert found is not None
    _, inside, core = found
    # After ground_run metres with the strip on the ground, the strip's floor point (ground_run
    # inside the edge) became the spot; the grasp point stops on it.
    c = core.config
    assert (
        c.ground_run - c.spot_tolerance - 0.003 <= inside <= c.ground_run + c.spot_overshoot + 0.003
    )


def test_ground_never_reached_without_the_ground_seen_ahead_of_the_gripper():
    # The patch's edge seen, approached and passed, but never seen right ahead (e.g. entered
    # along its side): the grasp point is not known to be on the ground, so no success.
    assert _drive_to_ground(0.30, ahead=False, ticks=300) is None


def test_another_ground_colour_at_the_bottom_row_holds_the_ground_back():
    """A frame that shows another ground colour on the image's bottom row (or on the strip
    ahead) contradicts the strip's ground: one patch read in two colours under a tinted light,
    or two patches straddled. The run of ground ahead starts again once that is gone."""
    green = Detection(
        color="lightgreen", kind="ground", visible=True, distance=0.07, at_bottom=True
    )
    plain = _drive_to_ground(0.30)
    assert plain is not None
    assert _drive_to_ground(0.30, other=lambda k: green, ticks=400) is None
    for other in (green, msgspec.structs.replace(green, at_bottom=False, ahead=True)):
        # the other colour there until the strip has been ground for a while, then gone
        later = _drive_to_ground(0.30, other=lambda k, o=other: o if k < plain[0] else None)
        assert later is not None and later[0] > plain[0]
        assert later[1] >= plain[1] - 0.003  # no less deep inside than without it


def test_ir_reading_to_clearance_follows_the_calibration_curve():
    config = MotionConfig()
    assert clearance_from_reading(1000, config) == pytest.approx(0.010)
    assert clearance_from_reading(275, config) == pytest.approx(0.030)
    assert clearance_from_reading(80 + 10 / 2, config) == pytest.approx(0.095)
    assert clearance_from_reading(1023, config) == pytest.approx(0.008)
    assert clearance_from_reading(40, config) is None  # background
    assert clearance_from_reading(float("nan"), config) is None


def test_repellers_turn_away_from_the_obstacle_side():
    config = MotionConfig()
    left = [30, 400, 30, 30, 30, 30, 30, 30]  # sensor 1 looks 45 deg left
    right = [30, 30, 30, 30, 400, 30, 30, 30]
    assert repeller_rate(obstacles(left, SENSOR_ANGLES, config), config) < -0.5
    assert repeller_rate(obstacles(right, SENSOR_ANGLES, config), config) > 0.5
    near = repeller_rate(
        obstacles([30, 900, 30, 30, 30, 30, 30, 30], SENSOR_ANGLES, config), config
    )
    assert near < repeller_rate(obstacles(left, SENSOR_ANGLES, config), config)  # stronger nearer
    # Rear sensors barely matter while driving forward.
    rear = [30, 30, 30, 30, 30, 30, 900, 900]
    assert abs(repeller_rate(obstacles(rear, SENSOR_ANGLES, config), config)) < 0.05


def test_bad_input_never_crashes():
    core = MotionCore()
    bad_det = Detection(color="red", kind="object", visible=True, angle=float("nan"), distance=0.1)
    weird_prox = Proximity(header=HEADER, values=[1023, 30], angles=[])
    for dt in (-1.0, float("nan"), 0.0, 1e6):
        out = core.step(
            dt=dt,
            behaviors=behaviors(*("pursueTarget", "approachTarget", "avoidObstaclesTarget")),
            detections=Detections(
                header=HEADER, image_stamp=0, detections=[bad_det], target_color="red"
            ),
            proximity=weird_prox,
        )
        assert all(math.isfinite(w) for w in out.wheels)
        assert out.state.target_distance == -1.0  # the NaN fix was ignored
    assert core.time == pytest.approx(core.config.max_dt)  # only the capped 1e6 s counted


def test_config_file_overrides_and_errors(tmp_path):
    path = tmp_path / "motion.toml"
    path.write_text(
        "max_speed = 0.05\nfront_sensors = [2, 3]\n"
        '[bindings]\nsearchTarget = { mode = "explore", subject = "target" }\n'
    )
    config = load_motion_config(path)
    assert config.max_speed == 0.05 and config.front_sensors == (2, 3)
    assert resolve(["searchTarget"], config.bindings).explore == {"target"}
    assert "doArmUp" in config.bindings  # merged over the defaults
    bad = {
        "max_sped = 1\n": r"unknown field 'max_sped'",
        "max_speed = -1\n": r"'max_speed' is -1.*> 0",
        'max_speed = "fast"\n': r"'max_speed'.*a number",
        "ir_floor = 2000\n": r"'ir_floor'.*0\.\.1023",
        "front_sensors = [1, 9]\n": r"front_sensors.*0\.\.7",
        "ir_curve = [[10, 100], [20, 200]]\n": r"ir_curve.*decreasing",
        "stop_clearance = 0.2\n": r"slow_clearance.*stop_clearance",
        '[bindings]\nx = { mode = "fly" }\n': r"bindings\.x\.mode' is 'fly'; allowed",
        '[bindings]\nx = { mode = "pursue" }\n': r"bindings\.x\.subject.*target, ground",
        '[bindings]\nx = { mode = "open", subject = "target" }\n': r"takes no subject",
        "max_speed = [": r"not valid TOML",
    }
    assert_each_refused(path, load_motion_config, MotionConfigError, bad)


def test_a_grasped_brick_stays_at_the_grasp_point_while_carried():
    world = World(brick=(0.2, 0.0))
    core = MotionCore()
    core.step(
        dt=DT,
        behaviors=behaviors("doArmUp"),
        detections=world.detections(),
        odometry=world.odometry(),
    )
    holding = gripper(arm=0.0, opening=0.6, present=True)
    out = core.step(dt=DT, odometry=world.odometry(), gripper=holding)
    assert out.state.target_reached  # pinned to the grasp point, though seen 0.2 m away
    for _ in range(30):
        world.drive(0.05, 0.08)
        out = core.step(dt=DT, odometry=world.odometry(), gripper=holding)
    assert out.state.target_reached and out.state.target_distance == pytest.approx(0.060)
    # Released (fingers open, nothing between them): the estimate stays where it was left.
    out = core.step(dt=DT, odometry=world.odometry(), gripper=gripper(opening=1.0))
    world.drive(-0.05, -0.05, dt=1.0)
    out = core.step(dt=DT, odometry=world.odometry(), gripper=gripper(opening=1.0))
    assert not out.state.target_reached
    assert out.state.target_distance == pytest.approx(0.110, abs=1e-3)


def test_approach_without_pursuit_steers_by_dead_reckoning():
    """Pushing a brick hides the ground: approachGround alone must still turn toward its last fix."""
    world = World(brick=None)
    core = MotionCore()
    bearing = math.radians(40)
    seen = Detections(
        header=HEADER,
        image_stamp=0,
        ground_color="lightblue",
        detections=[seen_ground("lightblue", angle=bearing, distance=0.30)],
    )
    active = behaviors("approachGround", target=None, ground="lightblue")
    out = core.step(dt=DT, behaviors=active, odometry=world.odometry(), detections=seen)
    for _ in range(150):
        world.drive(*out.wheels)
        out = core.step(dt=DT, behaviors=active, odometry=world.odometry())
    # It drove toward the fix: the grasp point ends on the 40 deg ray, past the patch's edge,
    # and goes on (the ground was never seen under it, so it is not reached).
    ahead = (world.x + 0.06 * math.cos(world.theta), world.y + 0.06 * math.sin(world.theta))
    assert abs(math.atan2(ahead[1], ahead[0]) - bearing) < math.radians(6)
    assert math.hypot(*ahead) > 0.30
    assert not out.state.ground_reached and out.state.speed > 0


def test_the_reported_state_is_a_bus_message_that_survives_the_wire():
    """What the node publishes as it is: plain JSON types (no numpy scalars), every field valid."""
    from nad.bus_schemas import UNSTAMPED, MotionState, decode, encode

    core = MotionCore()
    seen = Detections(
        header=HEADER,
        image_stamp=0,
        target_color="red",
        detections=[
            Detection(
                color="red", kind="object", visible=True, angle=0.2, distance=0.3, role="target"
            )
        ],
    )
    out = _steps(core, 5, behaviors=behaviors("approachTarget"), detections=seen)[-1]
    assert isinstance(out.state, MotionState) and out.state.header == UNSTAMPED
    assert out.state.target_distance > 0 and out.state.modes
    assert decode(MotionState, encode(out.state)) == out.state


def test_a_started_arm_movement_completes_when_its_neuron_goes_off():
    """A new goal resets the sequence mid-movement: the arm must not stop between up and down."""
    core = MotionCore()
    _steps(core, 3, behaviors=behaviors("secureTarget"), gripper=gripper(arm=1.0))  # raising
    out = _steps(core, 120, behaviors=behaviors("determineBlueTarget"), gripper=gripper(arm=0.6))
    assert out[-1].arm < 0.02  # still relaxing to the raised attractor
    assert [o.arm for o in out] == sorted((o.arm for o in out), reverse=True)
