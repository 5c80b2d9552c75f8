"""Vision core: colour segmentation of camera frames into per-colour Detections (no bus here)."""

from nad.services.vision.config import (
    ColorSpec,
    VisionConfig,
    VisionConfigError,
    load_vision_config,
)
from nad.services.vision.core import Region, VisionCore, image_from_message
from nad.services.vision.debug import debug_image
from nad.services.vision.geometry import camera_model, default_camera_model

__all__ = [
    "ColorSpec",
    "Region",
    "VisionConfig",
    "VisionConfigError",
    "VisionCore",
    "camera_model",
    "debug_image",
    "default_camera_model",
    "image_from_message",
    "load_vision_config",
]
