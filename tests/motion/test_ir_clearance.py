"""Motion's IR curve on plain floats gives np.interp's values bit for bit."""

import numpy as np

from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import _interpolated, _reversed_curve, clearance_from_reading


def test_the_curve_on_floats_equals_np_interp_at_every_reading_and_between():
    readings, mm = _reversed_curve(MotionConfig().ir_curve)
    xs, ys = np.array(readings), np.array(mm)
    rng = np.random.default_rng(3)
    probes = [*range(-3, 1030), *readings, *rng.uniform(-5.0, 1030.0, 20_000).tolist()]
    for x in map(float, probes):
        assert _interpolated(x, readings, mm) == float(np.interp(x, xs, ys)), x


def test_a_clearance_falls_as_the_reading_rises_and_background_has_none():
    config = MotionConfig()
    assert clearance_from_reading(config.ir_floor, config) is None
    assert clearance_from_reading(float("nan"), config) is None
    near, far = clearance_from_reading(1000.0, config), clearance_from_reading(200.0, config)
    assert near is not None and far is not None and near < far
