"""A cheap camera between the rendered scene and the image vision gets (pure, seeded).

Order, as in a real camera: optics (defocus, motion blur while turning, vignetting), the sensor
(exposure with its slow auto-exposure drift, per-pixel and row noise), the ISP (white balance,
8-bit rounding, JPEG). Frame delivery (dropped, late) is decided per frame by :meth:`deliver`.
Every random number comes from the effect's own stream (``camera.noise``, ``camera.rows``,
``camera.drift``, ``camera.frames``), so one effect on or off never changes another's draws.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from nad.bus_schemas.robot import CONTROL_TICK
from nad.sim.realism.spec import CameraRealism, stream

FRESH, LATE, DROPPED = "fresh", "late", "dropped"


class CameraEffects:
    """The drawn camera parameters of one robot's camera, with its per-frame generators.

    ``apply(image, dt, omega)`` turns one rendered BGR uint8 frame into the delivered one;
    ``dt`` is the time since the previous frame (s, for the exposure drift), ``omega`` the
    robot's angular velocity (rad/s, for motion blur). ``fx`` is the focal length in pixels.
    """

    def __init__(self, spec: CameraRealism, seed: int, robot: int = 0, fx: float = 138.56):
        self.spec, self.fx = spec, fx
        self.noise_rng = stream(seed, "camera.noise", robot)
        self.rows_rng = stream(seed, "camera.rows", robot)
        self.drift_rng = stream(seed, "camera.drift", robot)
        self.frames_rng = stream(seed, "camera.frames", robot)
        s = spec
        self._log_drift = (
            float(self.drift_rng.normal(0.0, s.exposure_drift)) if s.exposure_drift > 0 else 0.0
        )  # start where the drift stands
        self._vignette: np.ndarray | None = None
        self.active = spec != CameraRealism()

    @property
    def gain(self) -> float:
        """Exposure times the current drift factor."""
        return self.spec.exposure * math.exp(self._log_drift)

    def _drift(self, dt: float) -> None:
        """Ornstein-Uhlenbeck step of the log gain: the auto-exposure wanders slowly."""
        s = self.spec
        if s.exposure_drift <= 0 or dt <= 0:
            return
        a = math.exp(-dt / s.exposure_tau)
        self._log_drift = a * self._log_drift + s.exposure_drift * math.sqrt(1 - a * a) * float(
            self.drift_rng.standard_normal()
        )

    def _vignetting(self, h: int, w: int) -> np.ndarray:
        if self._vignette is None or self._vignette.shape != (h, w):
            y, x = np.mgrid[0:h, 0:w].astype(np.float32)
            r2 = ((x - (w - 1) / 2) ** 2 + (y - (h - 1) / 2) ** 2) / (
                ((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2
            )
            self._vignette = (1.0 - self.spec.vignetting * r2).astype(np.float32)
        return self._vignette

    def _motion_blur(self, img: np.ndarray, omega: float) -> np.ndarray:
        """Turning by omega during the shutter time smears the image horizontally."""
        length = abs(omega) * self.spec.exposure_time * self.fx  # px
        if length < 0.5:
            return img
        n = int(math.ceil(length)) | 1  # odd kernel holding the smear, fractional ends
        k = np.zeros(n, dtype=np.float32)
        c = n // 2
        for i in range(n):
            d = abs(i - c)
            k[i] = min(1.0, max(0.0, length / 2 + 0.5 - d))
        k /= k.sum()
        return cv2.filter2D(img, -1, k[None, :], borderType=cv2.BORDER_REFLECT)

    def apply(self, image: np.ndarray, dt: float = CONTROL_TICK, omega: float = 0.0) -> np.ndarray:
        """The delivered frame (H, W, 3) uint8 BGR for one rendered frame."""
        if not self.active:
            return image
        s = self.spec
        self._drift(dt)
        img: np.ndarray = image.astype(np.float32)
        if s.blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), s.blur_sigma, borderType=cv2.BORDER_REFLECT)
        if s.exposure_time > 0:
            img = self._motion_blur(img, omega)
        h, w = img.shape[:2]
        if s.vignetting > 0:
            img *= self._vignetting(h, w)[:, :, None]
        gain = self.gain
        if gain != 1.0:
            img *= gain
        if s.noise_sigma > 0:
            img += self.noise_rng.standard_normal(img.shape, dtype=np.float32) * np.float32(
                s.noise_sigma
            )
        if s.row_noise > 0:
            img += self.rows_rng.standard_normal((h, 1, 1), dtype=np.float32) * np.float32(
                s.row_noise
            )
        wb = np.array([s.wb_blue, s.wb_green, s.wb_red], dtype=np.float32)
        if (wb != 1.0).any():
            img *= wb
        out: np.ndarray = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        if s.jpeg_quality > 0:
            ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(s.jpeg_quality)])
            decoded = cv2.imdecode(buf, cv2.IMREAD_COLOR) if ok else None
            if decoded is not None:
                out = decoded
        return out

    def deliver(self) -> str:
        """This frame's fate: FRESH, LATE (the previous one comes now, this one next) or
        DROPPED (the last delivered frame comes again). Draws nothing when both rates are 0."""
        s = self.spec
        if s.drop_rate <= 0 and s.late_rate <= 0:
            return FRESH
        u = float(self.frames_rng.random())
        if u < s.drop_rate:
            return DROPPED
        if u < s.drop_rate + s.late_rate:
            return LATE
        return FRESH
