"""Motion core: heading-direction and path-velocity dynamics, arm and gripper (no bus here)."""

from nad.services.motion.binding import (
    ActiveModes,
    Binding,
    BindingError,
    default_bindings,
    resolve,
)
from nad.services.motion.config import MotionConfig, MotionConfigError, load_motion_config
from nad.services.motion.core import MotionCore, MotionOutput

__all__ = [
    "ActiveModes",
    "Binding",
    "BindingError",
    "MotionConfig",
    "MotionConfigError",
    "MotionCore",
    "MotionOutput",
    "default_bindings",
    "load_motion_config",
    "resolve",
]
