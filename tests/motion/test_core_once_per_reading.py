"""What the core works out once per message (the hits beyond the grasped brick, pushing and
holding) is what working it out at each question gives."""

from __future__ import annotations

import numpy as np

from nad.bus_schemas import GripperState
from nad.services.motion.core import MotionCore
from nad.services.motion.obstacles import unmask
from tests.motion.kinematic_world import HEADER
from tests.motion.test_scene_memory import prox


def test_the_kept_hits_and_gripper_flags_equal_those_worked_out_afresh():
    core, c = MotionCore(), MotionCore().config
    rng = np.random.default_rng(754)
    pushed = held = 0
    for tick in range(400):
        readings = {f"s{i}": int(rng.integers(0, 1024)) for i in range(8) if rng.random() < 0.4}
        gripper = GripperState(
            header=HEADER,
            arm=float(rng.choice([0.0, 0.95, 1.0, rng.random()])),
            opening=float(rng.choice([0.05, 0.5, 0.95, rng.random()])),
            object_present=bool(rng.random() < 0.6),
        )
        core.step(
            dt=0.045,
            proximity=None if tick % 3 == 2 else prox(**readings),  # none now and then: kept
            gripper=None if tick % 5 == 4 else gripper,
        )
        g = core._gripper
        assert g is not None
        assert core._beyond_brick == unmask(core._hits, [(c.grasp_x, 0.0)], c)
        pushing = g.object_present and g.arm > 0.9 and g.opening > 0.9
        holding = g.object_present and 0.1 <= g.opening <= 0.9
        assert core._pushing() == pushing and core._holding() == holding
        pushed, held = pushed + pushing, held + holding
    assert pushed > 20 and held > 20
