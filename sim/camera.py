"""The robot's camera: a pinhole renderer of floor, patches, walls, obstacles and bricks.

Camera frame: X right, Y down, Z along the optical axis (tilted ``tilt`` below the heading).
Pixel centres sit at integer coordinates, so the principal point of a W x H image is
((W - 1) / 2, (H - 1) / 2) and fx = (W / 2) / tan(hfov / 2): the image edges are exactly at
+-hfov/2. Those are the intrinsics published in the CameraModel, and the only ones used here.

Drawing is back to front (painter's algorithm): background, arena floor, ground patches, wall
inner faces (from inside a convex arena they are behind everything), then the prisms
(obstacles, bricks, other robots) ordered by a separating-line test on their footprints, which is exact for
disjoint convex prisms standing on the floor. Polygons reaching behind the camera are clipped
at the near plane before projection.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from nad.bus_schemas import CameraModel
from nad.bus_schemas.robot import BODY_HEIGHT, BODY_RADIUS
from nad.services.camera.core import frozen
from nad.sim.arena import Arena
from nad.sim.colors import BGR, shade
from nad.sim.geometry import rectangle
from nad.sim.scenario import CameraSpec

# what the camera needs of a brick: (name, x, y, theta, size, colour)
BrickView = tuple[str, float, float, float, float, str]

NEAR = 0.004  # m
VIEWS_KEPT = 16  # frames render() keeps by pose (a few robots' last views)
SCENES_KEPT = 16  # scenes (prisms and their vertices) kept by what stands where
ROBOTS_KEPT = 64  # other robots' prisms kept by pose (every camera of a tick sees the same ones)
SHIFT = 4  # cv2 sub-pixel bits
SCALE = 1 << SHIFT
LIGHT = (0.45, 0.89)  # horizontal light direction, arena frame: faces toward it are brighter
Light = tuple[
    float, float
]  # such a direction (a realism profile may turn it: lighting.shading_turn)


def camera_model(spec: CameraSpec) -> CameraModel:
    w, h = spec.image_width, spec.image_height
    return CameraModel.from_fov(
        w,
        h,
        hfov=spec.hfov,
        vfov=spec.vfov,
        cam_height=spec.height,
        tilt=spec.tilt,
        forward=spec.forward,
    )


def shading_light(turn: float) -> Light:
    """Today's light direction on the faces turned by ``turn`` rad (exactly LIGHT for 0, so
    the ideal world renders bit for bit as before)."""
    if turn == 0:
        return LIGHT
    c, s = math.cos(turn), math.sin(turn)
    return LIGHT[0] * c - LIGHT[1] * s, LIGHT[0] * s + LIGHT[1] * c


def _face_shade(nx: float, ny: float, depth: float = 0.2, light: Light = LIGHT) -> float:
    """Brightness factor of a vertical face with outward normal (nx, ny)."""
    return 1.0 - depth + depth * (nx * light[0] + ny * light[1])


@dataclass
class _Prism:
    """Geometry of one prism ready for drawing."""

    footprint: np.ndarray  # (k, 2) ccw
    height: float
    normals: np.ndarray  # (k, 2) outward edge normals
    offsets: np.ndarray  # (k,)  normal . edge start
    side_colors: list
    top_color: tuple
    centre: np.ndarray = field(init=False, repr=False)  # the footprint's mean: drawing order
    cx: float = field(init=False, repr=False)  # the same as plain floats
    cy: float = field(init=False, repr=False)
    faces: tuple[np.ndarray, ...] = field(init=False, repr=False)  # _faces of its k sides

    def __post_init__(self) -> None:
        self.centre = self.footprint.mean(axis=0)
        self.cx, self.cy = self.centre.tolist()
        self.faces = _faces(len(self.footprint))

    @classmethod
    def build(
        cls, footprint: np.ndarray, height: float, color: tuple, light: Light = LIGHT
    ) -> _Prism:
        edges = np.roll(footprint, -1, axis=0) - footprint
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        offsets = np.einsum("ij,ij->i", normals, footprint)
        sides = [shade(color, _face_shade(nx, ny, light=light)) for nx, ny in normals]
        return cls(footprint, height, normals, offsets, sides, shade(color, 1.0))

    def vertices(self) -> np.ndarray:
        k = len(self.footprint)
        v = np.zeros((2 * k, 3))
        v[:k, :2] = self.footprint
        v[k:, :2] = self.footprint
        v[k:, 2] = self.height
        return v


@functools.lru_cache(maxsize=16)
def _faces(k: int) -> tuple[np.ndarray, ...]:
    """Per side face of a k-sided prism its four vertices in the prism's batch (bottom i, j,
    top j, i), as index arrays (read-only: shared by every prism of k sides)."""
    out = []
    for i in range(k):
        face = np.array([i, (i + 1) % k, k + (i + 1) % k, k + i], np.intp)
        face.flags.writeable = False
        out.append(face)
    return tuple(out)


@dataclass(frozen=True)
class _Scene:
    """What a frame projects for one placement of bricks, other robots and movers: every
    vertex in one batch (the arena's flat layers, then the prisms': obstacles, bricks, robots,
    movers) and each prism's vertices in it (``spans``: first, last + 1; ``starts``: their
    firsts counted from the first prism's, for ``reduceat``)."""

    vertices: np.ndarray
    prisms: list[_Prism]
    spans: list[tuple[int, int]]
    starts: np.ndarray


def _in_front(a: _Prism, b: _Prism, cam: tuple[float, float]) -> bool | None:
    """True if a occludes b, False if b occludes a, None if their footprints overlap."""
    for p, q, sign in ((a, b, True), (b, a, False)):
        # an edge of p with all of q beyond it separates them; the camera's side is in front
        beyond = q.footprint @ p.normals.T - p.offsets  # (kq, kp)
        sep = (np.minimum.reduce(beyond, axis=0) >= -1e-9).nonzero()[0]
        if sep.size:
            i = sep[0]
            # a Python bool: the caller tells True, False and None apart by identity
            cam_on_p_side = bool(
                cam[0] * p.normals[i, 0] + cam[1] * p.normals[i, 1] - p.offsets[i] < 0
            )
            return cam_on_p_side if sign else not cam_on_p_side
    return None


def clip_near(poly: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman against Z >= NEAR, camera frame (k, 3) -> (m, 3)."""
    out = _clip_rows(poly.tolist())  # plain floats: much faster than numpy scalars
    return np.array(out) if out else np.zeros((0, 3))


def _clip_rows(pts: list[list[float]]) -> list[list[float]]:
    """:func:`clip_near` on a polygon's vertices as lists of three floats."""
    out = []
    n = len(pts)
    for i in range(n):
        p, q = pts[i], pts[(i + 1) % n]
        p_in, q_in = p[2] >= NEAR, q[2] >= NEAR
        if p_in:
            out.append(p)
        if p_in != q_in:
            t = (NEAR - p[2]) / (q[2] - p[2])
            out.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), NEAR])
    return out


def _robot_prism(
    x: float, y: float, theta: float, light: Light = LIGHT
) -> tuple[_Prism, np.ndarray]:
    """Another robot as the camera sees it: its body disc as an octagon, BODY_HEIGHT tall."""
    a = theta + np.arange(8) * (np.pi / 4) + np.pi / 8
    r = BODY_RADIUS / math.cos(math.pi / 8)  # the octagon encloses the disc
    prism = _Prism.build(
        np.c_[x + r * np.cos(a), y + r * np.sin(a)], BODY_HEIGHT, BGR["robot"], light
    )
    return prism, prism.vertices()


class Camera:
    """Pinhole renderer of one arena: floor, patches, walls, obstacles, bricks and other robots
    drawn back to front as a BGR uint8 image from a robot's pose (``render``)."""

    def __init__(self, spec: CameraSpec, arena: Arena, light: Light = LIGHT):
        self.spec, self.light = spec, light
        self.model = camera_model(spec)
        m = self.model
        self.size = (spec.image_height, spec.image_width)
        self.k = np.array([m.fx, m.fy]), np.array([m.cx, m.cy])
        self._fxy, self._cxy = (m.fx, m.fy), (m.cx, m.cy)  # the same, as plain floats
        self._tilt = math.cos(spec.tilt), math.sin(spec.tilt)
        # a frame of background, copied for each render: filling a fresh array with a 3-byte
        # colour takes numpy ~200x as long as copying this
        self._blank = np.empty((*self.size, 3), dtype=np.uint8)
        self._blank[:] = np.array(BGR["background"], dtype=np.uint8)
        # flat layers (z = 0) then walls, each a polygon of 3-D vertices with its colour
        flats = [(np.c_[arena.corners, np.zeros(4)], BGR["floor"], True)]
        flats += [
            (np.c_[p.polygon, np.zeros(len(p.polygon))], BGR[p.color], p.convex)
            for p in arena.patches
        ]
        wh = arena.spec.wall_height
        walls = []
        for i in range(4):
            a, b = arena.corners[i], arena.corners[(i + 1) % 4]
            inward = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
            quad = np.array([[*a, 0.0], [*b, 0.0], [*b, wh], [*a, wh]])
            walls.append(
                (quad, shade(BGR["wall"], _face_shade(inward[0], inward[1], 0.06, light)), True)
            )
        self._polys = flats + walls
        self._obstacles = [
            _Prism.build(o.footprint, o.height, BGR[o.color], light) for o in arena.obstacles
        ]
        # each flat layer's vertices in the batch (first, last), its colour and convexity
        self._flats: list[tuple[int, int, tuple, bool]] = []
        start = 0
        for poly, color, convex in self._polys:
            self._flats.append((start, start + len(poly), color, convex))
            start += len(poly)
        self._static_parts = [p for p, _, _ in self._polys] + [
            o.vertices() for o in self._obstacles
        ]
        self._brick_cache: dict[str, tuple[BrickView, _Prism, np.ndarray]] = {}
        self._robot_cache: dict[tuple[float, float, float], tuple[_Prism, np.ndarray]] = {}
        self._scenes: dict[tuple, _Scene] = {}
        # the frames of the last poses asked for (a robot standing still, or each robot of
        # several, asks for the same view again: a fifth of an evaluation run's frames)
        self._views: dict[tuple, np.ndarray] = {}

    def pose(self, x: float, y: float, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """Optical centre (3,) and rotation rows (3, 3): arena -> camera frame."""
        c, s = math.cos(theta), math.sin(theta)
        ct, st = self._tilt
        f = self.spec.forward
        centre = np.array([x + f * c, y + f * s, self.spec.height])
        rot = np.array([[s, -c, 0.0], [-st * c, -st * s, -ct], [ct * c, ct * s, -st]])
        return centre, rot

    def _brick_prism(self, view: BrickView) -> tuple[_Prism, np.ndarray]:
        """Geometry of a brick, rebuilt only when it has moved."""
        name = view[0]
        cached = self._brick_cache.get(name)
        if cached is not None and cached[0] == view:
            return cached[1], cached[2]
        _, x, y, theta, size, color = view
        prism = _Prism.build(rectangle(x, y, size, size, theta), size, BGR[color], self.light)
        verts = prism.vertices()
        self._brick_cache[name] = (view, prism, verts)
        return prism, verts

    def _robot_prism(self, pose: tuple[float, float, float]) -> tuple[_Prism, np.ndarray]:
        """Another robot's geometry, built once per pose: with several robots each one's camera
        sees the same others in a tick (built per camera, it was a third of the render)."""
        cached = self._robot_cache.get(pose)
        if cached is None:
            if len(self._robot_cache) >= ROBOTS_KEPT:
                self._robot_cache.clear()
            cached = self._robot_cache[pose] = _robot_prism(*pose, self.light)
        return cached

    def render(
        self,
        x: float,
        y: float,
        theta: float,
        bricks: list[BrickView],
        robots: Sequence[tuple[float, float, float]] = (),
        movers: Sequence[tuple[np.ndarray, float]] = (),
    ) -> np.ndarray:
        """Image (H, W, 3) uint8 BGR of the scene seen from a robot at (x, y, theta), read-only
        over immutable bytes (``frozen``): the one kept for these poses, shared with whoever
        asks again (copy it to draw on it).

        bricks: (name, x, y, theta, size, colour name) of every brick to draw.
        robots: (x, y, theta) of the other robots, drawn as grey octagonal prisms (as unsaturated
        as the obstacles, so vision never takes one for a brick or a patch).
        movers: (footprint (k, 2) ccw, height) of the scripted bodies, drawn as obstacles.
        """
        placed = tuple((tuple(fp.ravel().tolist()), height) for fp, height in movers)
        where = (tuple(bricks), tuple(robots), placed)
        key = (x, y, theta, where)
        seen = self._views.get(key)
        if seen is None:  # else drawn from exactly these poses before: the same pixels
            scene = self._scenes.get(where)
            if scene is None:  # else the same prisms, where they stood for an earlier frame
                if len(self._scenes) >= SCENES_KEPT:
                    self._scenes.clear()
                scene = self._scenes[where] = self._scene(bricks, robots, movers)
            seen = self._draw(x, y, theta, scene)
            if len(self._views) >= VIEWS_KEPT:
                self._views.clear()
            self._views[key] = seen
        return seen

    def _scene(
        self,
        bricks: list[BrickView],
        robots: Sequence[tuple[float, float, float]],
        movers: Sequence[tuple[np.ndarray, float]],
    ) -> _Scene:
        """The arena's obstacles and these bricks, robots and movers as prisms, and every
        vertex of the frame in one batch."""
        shapes = [self._brick_prism(view) for view in bricks] + [
            self._robot_prism(r) for r in robots
        ]
        for fp, height in movers:
            prism = _Prism.build(fp, height, BGR["obstacle"], self.light)
            shapes.append((prism, prism.vertices()))
        prisms = [*self._obstacles, *(p for p, _ in shapes)]
        parts = [*self._static_parts, *(verts for _, verts in shapes)]
        start, spans = self._flats[-1][1], []
        for verts in parts[len(self._polys) :]:  # the prisms' (the flat layers' before them)
            spans.append((start, start + len(verts)))
            start += len(verts)
        starts = np.array([first - spans[0][0] for first, _ in spans], dtype=np.intp)
        return _Scene(np.concatenate(parts), prisms, spans, starts)

    def _draw(self, x: float, y: float, theta: float, scene: _Scene) -> np.ndarray:
        """The frame of ``scene`` from a robot at (x, y, theta), read-only (``frozen``)."""
        centre, rot = self.pose(x, y, theta)
        cam = (scene.vertices - centre) @ rot.T
        z = cam[:, 2]
        # z, or NEAR behind the near plane (a NaN z, only of a NaN pose, has NaN x and y too)
        safe_z = np.maximum(z, NEAR)
        fxy, cxy = self.k
        pix = cam[:, :2] / safe_z[:, None] * fxy + cxy
        # np.clip's arithmetic (max, then min) by the ufuncs themselves: np.clip reaches them
        # through three Python wrappers, which cost more than the clipping of ~60 points
        near = np.maximum(pix, -1e6)
        np.minimum(near, 1e6, out=near)
        near *= SCALE
        ipix = np.rint(near, out=near).astype(np.int32)
        zs = z.tolist()  # plain floats: a polygon's nearest vertex without a numpy call

        img = self._blank.copy()
        for first, last, color, convex in self._flats:
            depths = zs[first:last]
            if max(depths) >= NEAR:  # else wholly behind the near plane: clipped to nothing
                self._fill(img, cam, slice(first, last), min(depths), ipix, color, convex)
        boxes = self._screen_boxes(scene, zs, pix)
        visible = [
            (p, box, first)
            for p, (first, _), box in zip(scene.prisms, scene.spans, boxes, strict=True)
            if box is not None
        ]
        drawn = [(p, first) for p, _, first in visible]
        if len(visible) > 1:
            first_of = {id(p): first for p, _, first in visible}
            ordered = self._order([(p, box) for p, box, _ in visible], (centre[0], centre[1]))
            drawn = [(p, first_of[id(p)]) for p in ordered]
        centre_xy, centre_z = centre[:2], float(centre[2])
        for p, first in drawn:
            self._draw_prism(img, p, first, cam, zs, ipix, centre_xy, centre_z)
        return frozen(img)

    # ---- helpers ------------------------------------------------------------------------
    def _fill(self, img, cam, idx, z_min: float, ipix, color, convex: bool = True) -> None:
        """The polygon of vertices ``idx`` (``z_min`` their nearest depth), clipped at the near
        plane when it reaches behind it."""
        if z_min < NEAR:
            ipts = self._clipped(cam[idx].tolist(), ipix[idx].tolist())
            if ipts is None:
                return
        else:
            ipts = ipix[idx]
        if convex:
            cv2.fillConvexPoly(img, ipts, color, cv2.LINE_8, SHIFT)
        else:
            cv2.fillPoly(img, [ipts], color, cv2.LINE_8, SHIFT)

    def _clipped(self, rows: list[list[float]], points: list[list[int]]) -> np.ndarray | None:
        """A polygon (its vertices ``rows`` in the camera frame, ``points`` their sub-pixel
        points from the batch) clipped at the near plane as sub-pixel points, None for fewer
        than three: :func:`_clip_rows`, a vertex it keeps as its batch point and a vertex it
        adds (on the near plane) projected with the batch's arithmetic on plain floats (the
        same IEEE operations in the same order, ``round`` halving to even as ``np.rint``)."""
        fx, fy = self._fxy
        cx, cy = self._cxy
        out: list[int] = []  # u, v, u, v, ...: numpy reads a flat list faster than pairs
        n = len(rows)
        for i in range(n):
            p, q = rows[i], rows[i + 1 - n]  # q: the next vertex, the first after the last
            p_in, q_in = p[2] >= NEAR, q[2] >= NEAR
            if p_in:
                out += points[i]
            if p_in != q_in:
                t = (NEAR - p[2]) / (q[2] - p[2])
                u = (p[0] + t * (q[0] - p[0])) / NEAR * fx + cx
                v = (p[1] + t * (q[1] - p[1])) / NEAR * fy + cy
                if not (-1e6 <= u <= 1e6 and -1e6 <= v <= 1e6):  # as np.clip: far off the image
                    u, v = min(max(u, -1e6), 1e6), min(max(v, -1e6), 1e6)
                out += (round(u * SCALE), round(v * SCALE))
        return np.array(out, dtype=np.int32).reshape(-1, 2) if len(out) >= 6 else None

    def _screen_boxes(self, scene: _Scene, zs: list[float], pix: np.ndarray) -> list:
        """Per prism its pixel bounding box (u0, v0, u1, v1) if it may be in view, else None.
        The prisms' vertices follow each other in the batch, from the first prism's on, so
        each bound of every prism is one ``reduceat`` over them (u and v in one); its depths
        are a few plain floats (``zs``: every vertex's)."""
        if not scene.prisms:
            return []
        uvs, starts = pix[scene.spans[0][0] :], scene.starts
        uv0 = np.minimum.reduceat(uvs, starts).tolist()
        uv1 = np.maximum.reduceat(uvs, starts).tolist()
        h, w = self.size
        out: list[tuple | None] = []
        for (first, last), (u0, v0), (u1, v1) in zip(scene.spans, uv0, uv1, strict=True):
            depths = zs[first:last]
            if max(depths) < NEAR:
                out.append(None)
            elif min(depths) < NEAR:
                out.append((-math.inf, -math.inf, math.inf, math.inf))  # straddles the near plane
            elif u1 < -1 or u0 > w or v1 < -1 or v0 > h:
                out.append(None)
            else:
                out.append((u0, v0, u1, v1))
        return out

    @staticmethod
    def _order(visible: list[tuple[_Prism, tuple]], cam: tuple[float, float]) -> list[_Prism]:
        """Back to front. Start from centroid distance, then honour every exact occlusion pair."""
        prisms = [p for p, _ in visible]
        if len(prisms) < 2:
            return prisms
        boxes = [b for _, b in visible]
        cx, cy = cam
        dist = [math.hypot(p.cx - cx, p.cy - cy) for p in prisms]  # plain floats, as numpy's
        n = len(prisms)
        behind: list[set[int]] = [set() for _ in range(n)]  # behind[i]: drawn before i
        for i in range(n):
            bi = boxes[i]
            for j in range(i + 1, n):
                bj = boxes[j]
                if bi[2] < bj[0] or bj[2] < bi[0] or bi[3] < bj[1] or bj[3] < bi[1]:
                    continue  # no pixel in common: order does not matter
                front = _in_front(prisms[i], prisms[j], cam)
                if front is True:
                    behind[i].add(j)
                elif front is False:
                    behind[j].add(i)
        order: list[_Prism] = []
        done: set[int] = set()
        remaining = sorted(range(n), key=lambda i: -dist[i])
        while remaining:
            pick = next((i for i in remaining if behind[i] <= done), remaining[0])
            order.append(prisms[pick])
            done.add(pick)
            remaining.remove(pick)
        return order

    def _draw_prism(
        self, img, p: _Prism, base: int, cam, zs: list[float], ipix, centre_xy, centre_z: float
    ) -> None:
        """Prism ``p`` (its vertices from ``base`` on in the batch): the faces turned to the
        camera (at ``centre_xy``, ``centre_z`` high), then its top if the camera is above it."""
        k = len(p.footprint)
        facing = p.normals @ centre_xy - p.offsets > 0
        # the prism's vertices as views: a face is one gather by its index array
        own_cam, own_pix = cam[base : base + 2 * k], ipix[base : base + 2 * k]
        for i, turned in enumerate(facing.tolist()):
            if not turned:
                continue
            j = (i + 1) % k
            z = min(zs[base + i], zs[base + j], zs[base + k + j], zs[base + k + i])
            self._fill(img, own_cam, p.faces[i], z, own_pix, p.side_colors[i])
        if centre_z > p.height:
            top = slice(base + k, base + 2 * k)
            self._fill(img, cam, top, min(zs[top]), ipix, p.top_color)
