"""Light on the scene: intensity, a gradient across the arena, a tinted second light and a
floor that is not one flat grey (low-frequency texture and stains), applied to a rendered frame.

Each pixel is lit by the light at the point where its ray meets the floor (clamped to the
arena): exact for floor and patches, and close for bricks, walls and obstacles, as the light
changes over tens of centimetres, not over the size of a brick. Texture and stains are paint on
the floor and patches only: pixels that still hold a flat surface's exact colour after
rendering (the renderer shades only vertical faces). All of it is fixed per run (drawn from
the ``lighting.texture`` stream), so a lit arena looks the same from every pose.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from nad.sim.colors import BGR, PATCH_COLORS
from nad.sim.realism.spec import LightingRealism, stream

N_WAVES = 6  # cosines in the floor texture
FLAT_KEYS = np.array(
    [b | (g << 8) | (r << 16) for b, g, r in (BGR["floor"], *(BGR[c] for c in PATCH_COLORS))]
)


MAP_CELL = 0.005  # m: the light and paint are tabulated on this grid (they vary over cm)
MAP_MAX = 1024  # cells per side at most (large arenas get coarser cells)
STEP = 2  # px between the pixels whose floor point is computed


class Lighting:
    """The drawn lighting of one arena (width x depth m), for a camera of ``size`` (h, w) and
    intrinsics fx, fy, cx, cy. Light and paint are tabulated once on a grid over the arena;
    a frame looks them up (bilinear) at its pixels' floor points."""

    def __init__(
        self,
        spec: LightingRealism,
        seed: int,
        width: float,
        depth: float,
        size: tuple[int, int],
        intrinsics: tuple[float, float, float, float],
    ):
        self.spec, self.width, self.depth = spec, width, depth
        self.active = spec != LightingRealism()
        h, w = size
        fx, fy, cx, cy = intrinsics
        # rays of every STEP-th pixel: light and paint change over centimetres, so the factor
        # image is computed at that resolution and resized to the frame's
        v, u = np.mgrid[0:h:STEP, 0:w:STEP].astype(np.float64)
        self._grid = v.shape
        self._rays = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1).reshape(
            -1, 3
        )
        self._size = (h, w)
        rng = stream(seed, "lighting.texture")
        scale = spec.floor_texture_scale
        # wave vectors of random direction, wavelengths 0.5-2 x scale, random phases
        angles = rng.uniform(0, 2 * math.pi, N_WAVES)
        lengths = scale * rng.uniform(0.5, 2.0, N_WAVES)
        self._k = (
            np.stack([np.cos(angles), np.sin(angles)], axis=1) * (2 * math.pi / lengths)[:, None]
        )
        self._phase = rng.uniform(0, 2 * math.pi, N_WAVES)
        n = int(spec.stains)
        self._stains = (
            np.stack(
                [
                    rng.uniform(0, width, n),
                    rng.uniform(0, depth, n),
                    spec.stain_radius * rng.uniform(0.5, 1.5, n),
                ],
                axis=1,
            )
            if n
            else np.zeros((0, 3))
        )
        self._textured = spec.floor_texture > 0 or (n > 0 and spec.stain_darkness > 0)
        self._maps: tuple[np.ndarray, np.ndarray | None, float, float] | None = None

    def _tables(self) -> tuple[np.ndarray, np.ndarray | None, float, float]:
        """(light (ny, nx, 3), paint (ny, nx) or None, cells per m in x, in y), made once."""
        if self._maps is None:
            nx = max(2, min(MAP_MAX, round(self.width / MAP_CELL) + 1))
            ny = max(2, min(MAP_MAX, round(self.depth / MAP_CELL) + 1))
            gx, gy = np.meshgrid(np.linspace(0, self.width, nx), np.linspace(0, self.depth, ny))
            p = np.stack([gx.ravel(), gy.ravel()], axis=1)
            light = self.light(p).reshape(ny, nx, 3).astype(np.float32)
            paint = self.paint(p).reshape(ny, nx).astype(np.float32) if self._textured else None
            self._maps = (light, paint, (nx - 1) / self.width, (ny - 1) / self.depth)
        return self._maps

    def floor_points(self, centre: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """(h*w, 2) arena points where each pixel's ray meets the floor, clamped to the arena
        (rays at or above the horizon: 3 m out along their heading, then clamped)."""
        d = self._rays @ rot  # camera -> arena directions (rot's rows are the camera axes)
        horizontal = np.hypot(d[:, 0], d[:, 1]) + 1e-12
        t = np.where(d[:, 2] < -1e-9, -centre[2] / np.minimum(d[:, 2], -1e-9), 3.0 / horizontal)
        t = np.minimum(t, 3.0 / horizontal)
        x = np.clip(centre[0] + t * d[:, 0], 0.0, self.width)
        y = np.clip(centre[1] + t * d[:, 1], 0.0, self.depth)
        return np.stack([x, y], axis=1)

    def light(self, p: np.ndarray) -> np.ndarray:
        """(n, 3) BGR light factor at arena points p (n, 2)."""
        s = self.spec
        half = 0.5 * math.hypot(self.width, self.depth)
        dx, dy = math.cos(s.gradient_direction), math.sin(s.gradient_direction)
        proj = ((p[:, 0] - self.width / 2) * dx + (p[:, 1] - self.depth / 2) * dy) / half
        main = s.intensity * (1.0 + s.gradient * proj)
        out = np.repeat(main[:, None], 3, axis=1)
        if s.tint_strength > 0:
            cx, cy = s.tint_x * self.width, s.tint_y * self.depth
            g = np.exp(-((p[:, 0] - cx) ** 2 + (p[:, 1] - cy) ** 2) / (2 * s.tint_radius**2))
            out += s.tint_strength * g[:, None] * np.array([s.tint_blue, s.tint_green, s.tint_red])
        return out

    def paint(self, p: np.ndarray) -> np.ndarray:
        """(n,) relative brightness of the floor's paint at arena points p."""
        s = self.spec
        f = np.ones(len(p))
        if s.floor_texture > 0:
            waves = np.cos(p @ self._k.T + self._phase).sum(axis=1) / math.sqrt(N_WAVES / 2)
            f += s.floor_texture * waves / 2  # waves has std ~1: amplitude ~ +-floor_texture
        for sx, sy, r in self._stains:
            f -= s.stain_darkness * np.exp(
                -((p[:, 0] - sx) ** 2 + (p[:, 1] - sy) ** 2) / (2 * r * r)
            )
        return np.maximum(f, 0.0)

    def apply(self, image: np.ndarray, centre: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """The rendered frame (H, W, 3) uint8 BGR under this light, seen from camera pose
        (centre (3,), rot (3, 3): arena -> camera rows, as Camera.pose gives them)."""
        if not self.active:
            return image
        h, w = self._size
        light, paint, sx, sy = self._tables()
        p = self.floor_points(centre, rot)
        gh, gw = self._grid
        mx = cv2.resize(
            (p[:, 0] * sx).astype(np.float32).reshape(gh, gw),
            (w, h),
            interpolation=cv2.INTER_LINEAR,
        )
        my = cv2.resize(
            (p[:, 1] * sy).astype(np.float32).reshape(gh, gw),
            (w, h),
            interpolation=cv2.INTER_LINEAR,
        )
        factor = cv2.remap(light, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if paint is not None:
            px = image.astype(np.int32)
            key = px[:, :, 0] | (px[:, :, 1] << 8) | (px[:, :, 2] << 16)
            flat = np.isin(key, FLAT_KEYS)
            f = cv2.remap(paint, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            factor *= np.where(flat, f, np.float32(1.0))[:, :, None]
        out = image.astype(np.float32) * factor
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)
