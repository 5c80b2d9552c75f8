"""A pushing turn's heading as the camera measures it (services/motion/heading.py)."""

from __future__ import annotations

import math

import pytest

from nad.bus_schemas import Detection
from nad.bus_schemas.robot import WHEEL_BASE
from nad.services.motion.config import MotionConfig, MotionConfigError
from nad.services.motion.heading import PushTurnGain
from nad.services.motion.tracking import Pose

TRUST = MotionConfig(push_turn_gain=1.0, push_turn_learn=True)  # learning: off by default


def _patch(angle: float, area: float = 0.01) -> list[Detection]:
    return [
        Detection(
            color="lightblue", kind="ground", visible=True, angle=angle, distance=0.5, area=area
        ),
        Detection(color="green", kind="object", visible=True, angle=0.0, distance=0.07, area=0.15),
    ]


def _turn(turns: PushTurnGain, real_share: float, ticks: int, area=lambda k: 0.01) -> Pose:
    """Turn on the spot while pushing: the odometry 0.02 rad a tick, the robot ``real_share``
    of it, so a landmark's bearing falls by that much; one frame a tick."""
    pose = Pose()
    for k in range(ticks):
        pose = turns.update(Pose(0.0, 0.0, 0.02 * k), pushing=True, dt=0.045)
        turns.frame(_patch(0.3 - real_share * 0.02 * k, area(k)), own_color="green")
    return pose


def test_the_odometry_passes_unchanged_until_a_gain_is_measured():
    turns = PushTurnGain(TRUST)
    raw = [Pose(0.01 * k, 0.002 * k, 0.03 * k) for k in range(20)]
    assert [turns.update(p, pushing=k % 2 == 0, dt=0.045) for k, p in enumerate(raw)] == raw


def test_without_a_brick_the_turn_is_the_odometry_s():
    turns = PushTurnGain(MotionConfig(push_turn_gain=0.5))
    pose = Pose()
    for k in range(50):
        pose = turns.update(Pose(0.0, 0.0, 0.02 * k), pushing=False, dt=0.045)
    assert pose.theta == pytest.approx(0.98)


def test_a_prior_gain_scales_a_pushing_turn_and_keeps_the_travel():
    turns = PushTurnGain(MotionConfig(push_turn_gain=0.5, push_turn_learn=False))
    turns.update(Pose(), pushing=True, dt=0.045)
    pose = turns.update(Pose(0.0, 0.0, 1.0), pushing=True, dt=0.045)
    assert pose.theta == pytest.approx(0.5)
    # then straight on 0.1 m by the odometry: the same 0.1 m, along the corrected heading
    pose = turns.update(Pose(0.1 * math.cos(1.0), 0.1 * math.sin(1.0), 1.0), pushing=True, dt=0.045)
    assert (pose.x, pose.y) == pytest.approx((0.1 * math.cos(0.5), 0.1 * math.sin(0.5)))


def test_the_gain_is_learned_from_a_landmark_s_bearing():
    turns = PushTurnGain(TRUST)
    pose = _turn(turns, real_share=0.4, ticks=150)
    assert turns.samples >= 4
    assert turns.gain == pytest.approx(0.4, abs=0.05)
    # the pose turned much less than the odometry's 2.98 rad (its first 0.5 rad at gain 1)
    assert 0.4 * 2.98 < pose.theta < 0.65 * 2.98


def test_a_landmark_cut_by_the_image_side_measures_nothing():
    turns = PushTurnGain(TRUST)
    _turn(turns, real_share=0.4, ticks=150, area=lambda k: 0.01 * (1 + 0.3 * (k % 2)))
    assert turns.samples == 0 and turns.gain == 1.0


def test_the_gain_s_bounds_must_be_ordered():
    with pytest.raises(MotionConfigError, match="push_gain_min"):
        MotionConfig.from_dict({"push_gain_min": 1.0, "push_gain_max": 0.5})


def _turn_in_the_simulator(brick: bool) -> float:
    """The robot's real share of the encoders' turn, turning on the spot as a pushing search
    does (0.48 rad/s on a 2.5 cm arc) for 3 s, with a brick between the open fingers or not."""
    from nad.sim.scenario import parse_scenario
    from nad.sim.world import Commands, World

    world = World(
        parse_scenario(
            {
                "name": "turn",
                "arena": {"width": 1.0, "depth": 1.0},
                "robot": {"x": 0.5, "y": 0.5, "theta": 0.0, "arm": 1.0, "opening": 1.0},
                "bricks": [{"name": "b", "color": "blue", "x": 0.562 if brick else 0.9, "y": 0.5}],
            }
        )
    )
    w, v, half = 0.48, 0.025 * 0.48, WHEEL_BASE / 2
    for _ in range(round(3 / 0.045)):
        world.step(Commands(left=v - w * half, right=v + w * half), 0.045)
    return world.robot_pose().theta / world.odometry().theta


def test_the_simulator_s_pushing_turn_slips_and_a_free_one_does_not():
    # the fact the prior push_turn_gain stands for (about half), and that it is the brick's
    assert 0.3 < _turn_in_the_simulator(brick=True) < 0.75
    assert _turn_in_the_simulator(brick=False) == pytest.approx(1.0, abs=0.02)
