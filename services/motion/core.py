"""The motion core: active motor neurons + sensors -> wheel speeds, arm set-point, gripper command.

Dynamical-systems approach (Schoner, Bicho): the heading direction phi relaxes to attractors at
the subjects' bearings and away from IR repellers; its rate omega = dphi/dt, evaluated at the
current heading (phi = 0 in the robot frame), is the turning rate. The path velocity v relaxes
with ``speed_tau`` to a desired speed that falls to zero as the subject reaches the grasp point.
Wheels: v_l = v - omega b/2, v_r = v + omega b/2. Pure and deterministic: time is the sum of
the ``dt`` passed in; there is no bus and no clock here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

from nad.bus_schemas import (
    UNSTAMPED,
    Behaviors,
    Detection,
    Detections,
    GripperState,
    MotionState,
    Odometry,
    Proximity,
    SceneMemoryState,
)
from nad.bus_schemas.motion import UNKNOWN_DISTANCE
from nad.bus_schemas.perception import AHEAD_DISTANCE
from nad.services.motion.approach import WallApproach
from nad.services.motion.binding import ActiveModes, resolve
from nad.services.motion.config import MotionConfig
from nad.services.motion.heading import PushTurnGain
from nad.services.motion.obstacles import (
    SEEN_SENSOR,
    Obstacle,
    obstacles,
    repeller_rate,
    speed_cap,
    unmask,
    wrap,
)
from nad.services.motion.scene_memory import Attraction, SceneMemory
from nad.services.motion.stall import FeltObstacles, StallWatch, View, landmarks
from nad.services.motion.tracking import Pose, Track, find_detection

GripperAction = Literal["open", "close", "hold"]


def _other_ground_near(detections: Detections, color: str | None) -> bool:
    """Another ground colour than ``color`` covers the strip ahead or reaches the image's
    bottom row: the floor between the robot and the strip, or the strip itself."""
    return any(
        d.visible and d.kind == "ground" and d.color != color and (d.ahead or d.at_bottom)
        for d in detections.detections
    )


def _stall_watch(c: MotionConfig, window: float) -> StallWatch:
    """A watch for a pose that does not change while driven, over ``window`` s."""
    return StallWatch(window, c.stall_bearing, c.stall_distance, c.stall_turn, c.stall_travel)


@dataclass
class Exploration:
    """One subject's search: a heading attractor turning on an arc, then a straight wander."""

    heading: float  # rad, odometry frame: the attractor (turning) or the wander heading
    direction: float = 1.0  # +1 counter-clockwise, -1 clockwise; flips when the turn is blocked
    turned: float = 0.0  # rad swept in this turn
    wander_left: float = 0.0  # m still to translate (> 0: wandering)
    blocked: float = 0.0  # s the wander has been stopped by an obstacle
    wanders: int = 0
    circles: int = 0  # full turns on the spot since the last wander
    led: bool = False  # the wander heading comes from the scene memory
    error: float = math.inf  # rad, last tick's |wander heading - heading|
    escape: bool = False  # a memory-led wander was blocked: the next leaves at a fixed angle
    to_estimate: bool = False  # pushing toward a dead-reckoned estimate beyond view range

    def start_wander(self, theta: float, c: MotionConfig, pull: Attraction | None = None) -> None:
        # Toward the scene memory's attractor (unexplored floor, remembered sightings); without
        # one, successive wanders leave at different angles from the current heading, so a robot
        # boxed in by a wall or obstacle does not try the same way again. After a memory-led
        # wander was blocked, one wander at a fixed angle: the memory would pull the same way
        # again, into the trap (a gap between a post and a wall) that stopped it.
        if self.escape:
            pull, self.escape = None, False
        self.led = pull is not None
        self.error = math.inf
        if pull is not None:
            self.heading = theta + wrap(pull.direction - theta)
        else:
            self.heading = theta + (0.0, 2.1, -2.1, math.pi)[self.wanders % 4]
        # To a remembered sighting: all the way (its camera view ends the search on the way).
        # To unexplored floor: as far as it lies on the whole (the camera looks at new floor all
        # the way, and a turn on the spot there sees more than one here).
        self.wander_left = c.explore_travel if pull is None else max(c.memory_travel, pull.distance)
        self.blocked, self.turned, self.circles = 0.0, 0.0, 0
        self.wanders += 1


@dataclass(frozen=True)
class MotionOutput:
    """What motion control commands for one tick: wheel speeds, arm set-point, gripper action, and
    the state it reports."""

    wheels: tuple[float, float]  # (left, right) m/s
    arm: float  # set-point, 0.0 raised .. 1.0 lowered
    gripper: GripperAction
    state: MotionState
    memory: SceneMemoryState | None = None  # the scene memory's view, every memory_period


class MotionCore:
    """Call :meth:`step` once per control tick. Inputs that are None keep their last value
    (behaviors, proximity, gripper), mean "no new camera frame" (detections), or make the core
    dead-reckon from its own commands (odometry)."""

    # the active labels, their modes and the modes' names, resolved last (see _resolved)
    _modes: tuple[tuple[str, ...], ActiveModes, tuple[str, ...]] | None = None
    # the wall a pushing robot last met (odometry x, y and bearing; see _note_walls)
    _wall_seen: tuple[float, float, float] | None = None
    _walls_near: list[Obstacle] = []  # this tick's IR hits near the body, pushing (_note_walls)
    # the IR hits but the brick at the grasp point (unmask), worked out once per reading
    _beyond_brick: Sequence[Obstacle] = ()
    _was_pushing = False
    _lost_at: tuple[float, float] | None = None  # where a pushed brick last slipped out (odometry)
    # what the newest gripper state says (see _pushing, _holding), worked out once per state
    _pushing_now = _holding_now = False

    def __init__(self, config: MotionConfig | None = None) -> None:
        self.config = config or MotionConfig()
        self.time = 0.0
        self.pose = Pose()
        self.speed = 0.0
        self.turn_rate = 0.0
        self.arm: float | None = None
        self._arm_goal: float | None = None  # the last attractor switched on
        self.tracks = {"target": Track(), "ground": Track()}
        self._labels: list[str] = []
        self._colors: dict[str, str | None] = {"target": None, "ground": None}
        self._hits: list[Obstacle] = []  # the newest Proximity's IR hits, computed once per reading
        self._gripper: GripperState | None = None
        self._explore_attractor: dict[str, Exploration] = {}  # subject -> its search
        self._command = (0.0, 0.0)  # last (v, omega) sent, for dead reckoning without odometry
        self._ground_ahead: float | None = None  # m driven with the ground ahead of the gripper
        self._pose_before: Pose | None = None  # the pose of the tick before
        self._ahead_seen_at = -math.inf
        self._ground_spot: tuple[float, float] | None = None  # odometry point seen to be ground
        self._under_frames = 0  # frames in a row the ground flanked the pushed brick (under)
        # The spot's floor seen as ground: a segment across the heading it was seen with
        # (odometry theta), this far to each side of the spot.
        self._spot_heading = 0.0
        self._spot_reach = 0.0
        self._dt = 0.0
        self._other_bricks: list[tuple[float, float]] = []  # (bearing, distance) in the last frame
        c = self.config
        self._stall = _stall_watch(c, c.stall_window)
        self._view: View | None = None  # landmarks of this tick's frame (None: no new frame)
        # A search pushing its brick into a wall the camera cannot see: the IR sensors that see
        # something other than the brick are the landmarks (their clearances do not change).
        self._wedge = _stall_watch(c, c.stall_window)
        self._turn_wedge = replace(self._wedge, min_travel=math.inf)  # turning only
        self._ir_view: View | None = None
        self._lost: set[str] = set()  # approached subjects a wedge showed wrong: searched for
        # A wander without a brick pinned between two things (a post and a wall closer than the
        # robot is wide): the IR on both sides keeps its clearances while the commands drive.
        self._pinned = _stall_watch(c, c.wander_pinned_window)
        self._backing_until = -math.inf  # s: backing off a stall until then
        self._felt, self._turns = FeltObstacles(), PushTurnGain(c)  # turns: heading.py
        self._walls = WallApproach(c)  # approaching a target against a wall, corner or post
        # Driving at the target straight ahead while its IR reading does not rise: it touches the
        # robot (a dark brick reads low, so the IR curve puts it farther than it is).
        self._touch_since: float | None = None
        self._touch_reading = 0.0
        self._touch_travel = 0.0
        self._target_touching = False
        # Lateral offset of a pushed brick from the gripper's axis, m (left positive): open
        # fingers leave it room, so it is the brick's centre, not the axis, that must reach a spot.
        self._pushed_offset = 0.0
        # The scene memory: reset when the organization determines a colour other than the one
        # it had for a subject (a new goal; a regeneration determines the same again).
        self.memory = SceneMemory(c)
        self._goal_colors: dict[str, str | None] = {"target": None, "ground": None}
        self._frame_time = 0.0
        self._memory_due = 0.0
        # build the memory's view when due (False: nobody reads motion/memory, see MotionNode)
        self.show_memory = True
        self._attraction: Attraction | None = None
        self._searching: str | None = None

    # -- inputs ------------------------------------------------------------------------------
    def _take_inputs(self, dt, behaviors, detections, proximity, odometry, gripper) -> None:
        if behaviors is not None:
            self._take_behaviors(behaviors)
        self._ir_view = None
        if proximity is not None:
            angles = (
                proximity.angles
                if len(proximity.angles) == len(proximity.values)
                else self.config.sensor_angles
            )
            self._hits = obstacles(proximity.values, angles, self.config)
            self._beyond_brick = unmask(self._hits, [(self.config.grasp_x, 0.0)], self.config)
            self._ir_view = {
                f"ir{ob.sensor}": (ob.direction, ob.clearance) for ob in self._beyond_brick
            }
        if gripper is not None:
            self._gripper = gripper
            present, opening = gripper.object_present, gripper.opening
            self._pushing_now = present and gripper.arm > 0.9 and opening > 0.9
            self._holding_now = present and 0.1 <= opening <= 0.9
        if odometry is not None and all(
            map(math.isfinite, (odometry.x, odometry.y, odometry.theta))
        ):
            raw = Pose(odometry.x, odometry.y, odometry.theta)
            moving = self._resolved().moves
            self.pose = self._turns.update(raw, self._pushing() and moving, dt)
        else:
            self.pose = self.pose.moved(*self._command, dt)
        previous, self._pose_before = self._pose_before or self.pose, self.pose
        if self._holding():
            # A grasped brick moves with the robot: its centre stays at the grasp point.
            target = self.tracks["target"]
            target.aim = self.pose.to_odometry(self.config.grasp_x, 0.0)
        self._track_ground_ahead(previous, detections)
        self.memory.decay(dt)
        if proximity is not None:
            self.memory.feel(self.pose, self._shadowing_hits())
        if detections is not None:
            self.memory.look(
                self.pose,
                detections,
                self.time - self._frame_time,
                occluded=self._pushing() or self._holding(),
            )
            self._frame_time = self.time
        self._view = None
        if detections is not None:
            self._take_view(detections)
            self._turns.frame(detections.detections, self.tracks["target"].color)
        self._update_tracks(detections)

    def _shadowing_hits(self) -> Sequence[Obstacle]:
        """The IR hits whose cone behind counts as looked at (scene memory): not the brick
        between the fingers (``shadow_mask_brick``): nothing hides behind it but a view."""
        g, c = self._gripper, self.config
        if c.shadow_mask_brick and g is not None and g.object_present:
            return self._beyond_brick
        return self._hits

    def _take_behaviors(self, behaviors: Behaviors) -> None:
        """The active behaviors and the goal's colours; a goal colour changed clears the memory."""
        self._labels = [b.label for b in behaviors.active]
        self._colors = {"target": behaviors.target_color, "ground": behaviors.ground_color}
        for subject, color in self._colors.items():
            known = self._goal_colors[subject]
            if color is not None and known is not None and color != known:
                self.memory.reset()
            if color is not None:
                self._goal_colors[subject] = color

    def _take_view(self, detections: Detections) -> None:
        """The landmarks in view and the other bricks seen (angle, distance), to steer around."""
        target_color = self.tracks["target"].color
        self._view = landmarks(detections.detections, target_color)
        self._other_bricks = [
            (d.angle, d.distance)
            for d in detections.detections
            if d.kind == "object"
            and d.visible
            and d.color != target_color
            and math.isfinite(d.angle)
            and math.isfinite(d.distance)
        ]

    def _update_tracks(self, detections: Detections | None) -> None:
        """Each track on its colour (the goal's, else vision's) and fixed on its detection; the
        held target's is not (the gripper hides it)."""
        for subject, track in self.tracks.items():
            color = self._colors[subject]
            if detections is not None and color is None:
                color = detections.target_color if subject == "target" else detections.ground_color
            if color is not None and color != track.color:
                track.reset(color)  # a new target or ground: the old fix is meaningless
            if detections is None:
                continue
            det = find_detection(detections.detections, track.color, subject)
            if det is not None and not (subject == "target" and self._holding()):
                extra = (
                    self.config.object_half_depth
                    if subject == "target"
                    else self.config.ground_margin
                )
                track.fix(det, self.pose, extra, self.time)

    def _track_ground_ahead(self, previous: Pose, detections: Detections | None) -> None:
        """How far the robot has driven forward while every frame showed the ground patch right
        in front of the gripper: once that exceeds ``ground_run``, the floor under the grasp
        point (and so under a carried or pushed brick) was seen to be ground."""
        now = self.pose
        # Forward travel measured by odometry (a robot pushing a wall does not get closer).
        v_dt = (now.x - previous.x) * math.cos(now.theta) + (now.y - previous.y) * math.sin(
            now.theta
        )
        ahead_now = False
        if detections is not None:
            color = self.tracks["ground"].color
            det = find_detection(detections.detections, color, "ground") if color else None
            ahead_now = det is not None and det.ahead
            self._track_ground_under(det)
            if (ahead_now or self._ground_ahead is not None) and _other_ground_near(
                detections, color
            ):
                # The view contradicts itself (one patch in two colours under a tinted light)
                # or the robot straddles two patches: the strip alone does not show that the
                # brick will stand on this ground, so a run starts again.
                ahead_now, self._ground_ahead = False, None
            if ahead_now:
                self._ahead_seen_at = self.time
                if self._ground_ahead is None:
                    self._ground_ahead = 0.0
            elif self.time - self._ahead_seen_at > self.config.ground_ahead_gap:
                self._ground_ahead = None  # a frame or two without it (the brick's edge) is noise
        if self._ground_ahead is not None:
            self._ground_ahead += v_dt if v_dt > 0.0 else 0.0  # max(0.0, v_dt)
            if (
                ahead_now
                and self._ground_ahead >= self.config.ground_run
                and (self._ground_spot is None or self._spot_missed(self._ground_spot))
            ):
                # The strip straight ahead has been ground for a while: that floor point is
                # known to be inside the patch (ground_run past its near edge); the grasp point
                # (and the brick) goes there. A spot set again, deep in the patch, goes a little
                # behind the newest row, which may lie on the far edge: the floor the strip
                # covered on the way there is ground.
                again = self._ground_spot is not None
                inset = min(self.config.spot_inset, self._ground_ahead) if again else 0.0
                self._set_spot(AHEAD_DISTANCE - inset, 0.0, self.config.ahead_half_width)

    def _track_ground_under(self, det: Detection | None) -> None:
        """While pushing: the ground flanks the brick on both sides of the image's bottom row
        (vision's ``under``) for ``under_frames`` frames in a row. A patch is convex, so the
        floor between the flanks, under the brick, is ground: the spot is that row's floor
        point on the brick's line (or the grasp point, if the row is nearer). This knows a brick
        is inside when the strip ahead never is ground (the patch ends at a wall beyond it)."""
        c = self.config
        under = det is not None and det.under and self._pushing()
        self._under_frames = self._under_frames + 1 if under else 0
        if (
            det is None
            or self._under_frames < c.under_frames
            or (self._ground_spot is not None and not self._spot_missed(self._ground_spot))
        ):
            return
        row = max(c.grasp_x, det.distance * math.cos(det.angle))
        self._set_spot(row, self._pushed_offset, 0.0)  # only the brick's own line is known

    def _set_spot(self, x: float, y: float, reach: float) -> None:
        """The floor at (x, y), robot frame, was seen to be ground, and ``reach`` to each side
        of it across the heading (the width of vision's strip)."""
        self._ground_spot = self.pose.to_odometry(x, y)
        self._spot_heading, self._spot_reach = self.pose.theta, reach

    def _spot_missed(self, spot: tuple[float, float]) -> bool:
        """The grasp point has come level with the spot but is not on it: it passes to the side
        (the heading drifted, e.g. pushed off by a wall) or went beyond. A robot cannot move
        sideways, and turning back to a spot behind circles; so while the strip ahead is still
        ground, that strip is the new spot, straight ahead."""
        sx, sy = self.pose.to_robot(*spot)
        return sx - self.config.grasp_x <= self.config.spot_tolerance and not self._on_spot(sx, sy)

    def _on_spot(self, sx: float, sy: float) -> bool:
        """Is the brick's centre (the grasp point, beside it by a pushed brick's offset) on the
        floor seen as ground at the spot (sx, sy), robot frame? Measured in the frame of the
        heading the spot was seen with: up to spot_tolerance short of it, spot_overshoot beyond,
        and to the side within the seen strip (its half-width less spot_strip_margin) or
        spot_lateral_tolerance, whichever is larger. A robot that turned after seeing the spot
        (pushed off by a wall) still has the brick on the strip it saw."""
        c = self.config
        rel = wrap(self._spot_heading - self.pose.theta)
        dx, dy = c.grasp_x - sx, self._pushed_offset - sy  # from the spot to the brick's centre
        along = dx * math.cos(rel) + dy * math.sin(rel)
        across = -dx * math.sin(rel) + dy * math.cos(rel)
        side = max(c.spot_lateral_tolerance, self._spot_reach - c.spot_strip_margin)
        return -c.spot_tolerance <= along <= c.spot_overshoot and abs(across) <= side

    def _range_target_by_ir(self, detections: Detections | None) -> None:
        """A target seen at the image bottom straight ahead is nearer than vision can tell (its
        lower edge is below the image); the front IR sensors then measure it: its near face is
        at their clearance. So a brick right at the gripper is recognised as the target at the
        grasp point, not taken for an obstacle in front of a target further away."""
        track, c = self.tracks["target"], self.config
        if detections is None:
            return  # no new frame: what was seen last still holds
        det = (
            None
            if track.aim is None or self._holding()
            else find_detection(detections.detections, track.color, "target")
        )
        ahead = (
            []
            if det is None or not det.at_bottom or abs(det.angle) > c.ir_range_bearing
            else [
                ob
                for ob in self._ir_hits()
                if abs(ob.direction) <= c.ir_range_bearing and ob.sensor in c.front_sensors
            ]
        )
        self._watch_touch(ahead)
        self._measure_pushed_offset(det)
        if det is None or not ahead:
            return
        near = min(ob.clearance for ob in ahead)
        reach = c.robot_radius + near + c.object_half_depth  # a measurement: it replaces the bound
        track.aim = self.pose.to_odometry(reach * math.cos(det.angle), reach * math.sin(det.angle))

    def _measure_pushed_offset(self, det: Detection | None) -> None:
        """Where the pushed brick sits between the open fingers: seen at the image bottom, its
        angle from the camera (``camera_forward`` ahead of the centre) and the grasp distance."""
        c = self.config
        if not self._pushing():
            self._pushed_offset = 0.0
        elif det is not None and det.at_bottom and abs(det.angle) <= c.ir_range_bearing:
            offset = (c.grasp_x - c.camera_forward) * math.tan(det.angle)
            self._pushed_offset = max(-c.pushed_offset_max, min(c.pushed_offset_max, offset))

    def _watch_touch(self, ahead: list[Obstacle]) -> None:
        """Over a stall window the commands drove at least ``stall_travel`` at the target seen
        straight ahead and its front IR reading did not rise: the brick touches the robot (it
        is pushed along, or against something), whatever distance the IR curve gives it."""
        c = self.config
        if not ahead:
            self._touch_since, self._target_touching = None, False
            return
        reading = max(ob.reading for ob in ahead)
        if self._touch_since is None:
            self._touch_since, self._touch_reading, self._touch_travel = self.time, reading, 0.0
            return
        self._touch_travel += max(0.0, self._command[0]) * self._dt
        if self.time - self._touch_since >= c.stall_window:
            if self._touch_travel >= c.stall_travel and reading <= self._touch_reading * (
                1 + c.touch_rise
            ):
                self._target_touching = True
            self._touch_since, self._touch_reading, self._touch_travel = self.time, reading, 0.0

    def _pushing(self) -> bool:
        """A brick between the open fingers of the lowered arm: it moves only if pushed."""
        return self._pushing_now

    def _holding(self) -> bool:
        """The fingers are closed on something: an object between them, opening in between."""
        return self._holding_now

    # -- heading direction -------------------------------------------------------------------
    def _seen(self, subject: str) -> bool:
        return self.time - self.tracks[subject].last_fix <= self.config.seen_timeout

    def _heading_rate(self, modes: ActiveModes, relative: dict, found: list) -> float:
        rate = self._target_rate(modes, relative)
        # an approach whose estimate was dropped searches for its subject until it is seen
        self._lost = {s for s in self._lost & modes.approach if self.tracks[s].aim is None}
        for subject in sorted((modes.explore - modes.pursue) | self._lost):
            rate += self._explore_rate(subject, relative[subject])
        for subject in set(self._explore_attractor) - modes.explore - self._lost:
            del self._explore_attractor[subject]
        if modes.avoid or self._wandering():
            rate += repeller_rate(found, self.config)
        return rate

    def _target_rate(self, modes: ActiveModes, relative: dict) -> float:
        c = self.config
        rate = 0.0
        # The target attractor: pursuit steers by the seen angle; an approach on its own (e.g. a
        # pushed brick hides the ground) steers by the dead-reckoned one, as the paper's path
        # planning uses the estimated target position. Sorted: float sums independent of order.
        for subject in sorted(modes.pursue | modes.approach):
            if subject == "ground" and self._ground_spot is not None:
                # Heading for the spot with the brick's centre, not the gripper's axis, on it.
                sx, sy = self.pose.to_robot(*self._ground_spot)
                rate += c.attractor_strength * math.sin(math.atan2(sy - self._pushed_offset, sx))
                continue
            if (
                subject == "ground"
                and self._ground_ahead is not None
                and self.time - self._ahead_seen_at <= self._dt / 2
            ):
                # The strip ahead is ground in this frame: straight on until a spot of it is
                # sure. In a frame where it is not (the robot runs along the patch's edge, the
                # strip half outside), steer toward the patch again, or it drives out.
                continue
            if relative[subject] is not None:
                aim = self._lined_up_aim(relative) if subject == "target" else relative[subject]
                rate += c.attractor_strength * math.sin(math.atan2(aim[1], aim[0]))
        return rate

    def _explore_rate(self, subject: str, rel: tuple[float, float] | None) -> float:
        """The exploration attractor's pull on the heading for one searched subject."""
        c = self.config
        if rel is not None and self._far_estimate(subject, rel):
            return self._toward_estimate(subject, rel)
        if rel is not None and (self._seen(subject) or self._worth_facing(subject, rel)):
            # Seen: the search is over; hold the subject ahead until pursuit takes over.
            # Seen before (e.g. the ground while the target was searched): turn toward
            # where it was, rather than sweeping the whole circle.
            self._explore_attractor.pop(subject, None)
            bearing = math.atan2(rel[1], rel[0])
            side = math.copysign(1.0, bearing)
            if abs(bearing) > c.recall_facing and not self._free_to_turn(side):
                return -side * c.explore_strength  # the long way round, the brick kept free
            return c.explore_strength * math.sin(bearing)
        ex = self._search_of(subject)
        if ex.wander_left > 0:
            # Translating: hold the wander heading (chosen by the scene memory when it
            # leads); the repellers steer around obstacles.
            strength = c.memory_strength if ex.led else c.explore_strength
            return strength * math.sin(ex.heading - self.pose.theta)
        # An attractor moving on a circular arc: the heading follows it, turning on the spot.
        # After a full turn without a sighting the subject is out of view from here (too
        # far, or hidden behind something): drive off to look from elsewhere.
        pull = c.explore_strength * math.sin(ex.heading - self.pose.theta)
        # The attractor may not outrun the turn the robot can make (slower while pushing),
        # or the heading would lag by more than pi and turn back and forth.
        # (pushing: the turn the camera measured the robot to make, heading.py)
        can = c.push_turn_rate * self._turns.gain if self._pushing() else c.max_turn_rate
        sweep = min(abs(c.explore_rate), 0.8 * can)
        ex.heading += sweep * ex.direction * self._dt
        ex.turned += sweep * self._dt
        if ex.turned >= 2 * math.pi:
            ex.circles += 1
            ex.turned -= 2 * math.pi
        if self._turn_done(ex, subject):
            ex.start_wander(self.pose.theta, c, self._memory_pull(subject))
        return pull

    def _search_of(self, subject: str) -> Exploration:
        """``subject``'s search (begun at the first call); turning on the spot, it turns the
        other way when this side is not free, and leaves a wall it turns beside (pushing)."""
        c = self.config
        ex = self._explore_attractor.get(subject)
        if ex is None:
            turn = math.copysign(1.0, c.explore_rate)
            ex = self._explore_attractor[subject] = Exploration(
                self.pose.theta + c.explore_lead * turn, direction=turn
            )
        if ex.wander_left <= 0 and not self._free_to_turn(ex.direction):
            ex.direction = -ex.direction
            ex.heading, ex.turned = self.pose.theta + c.explore_lead * ex.direction, 0.0
        if ex.wander_left <= 0 and self._leave_wall(ex):
            ex.heading, ex.wander_left, ex.led = self.pose.theta, c.push_leave_travel, False
            self._wall_seen = None
            ex.error, ex.blocked, ex.turned, ex.circles = math.inf, 0.0, 0.0, 0
        return ex

    def _note_walls(self) -> list[Obstacle]:
        """Once a tick: where a pushed brick slipped out (it was pushed, now is not), and,
        pushing, the IR hits other than the brick within ``push_leave_clearance``, returned;
        the nearest is kept as the wall beside the robot (odometry position and bearing)."""
        c = self.config
        pushing = self._pushing()
        if self._was_pushing and not pushing:
            self._lost_at = (self.pose.x, self.pose.y)
        self._was_pushing = pushing
        if not (c.push_leave_wall and pushing):
            return []
        near = [ob for ob in self._beyond_brick if ob.clearance <= c.push_leave_clearance]
        if near:
            wall = self.pose.theta + min(near, key=lambda ob: ob.clearance).direction
            self._wall_seen = (self.pose.x, self.pose.y, wall)
        return near

    def _leave_wall(self, ex: Exploration) -> bool:
        """Does a pushing search's turn on the spot leave the wall it turns beside, straight
        ahead into the open (``push_leave_wall``)? A turn at a wall sweeps the brick into it
        until it slips out between the fingers; the organization takes it again, and the search
        starts a new turn at the same wall (a run turned so for 120 s). So: the nearest IR hit
        other than the brick within ``push_leave_clearance``, seen while pushing within
        ``push_leave_radius`` of here, is the wall; once the robot faces away from it (within
        ``push_leave_angle``) with nothing near ahead, it pushes the brick
        ``push_leave_travel`` straight on, and turns again there."""
        c = self.config
        near = self._walls_near
        seen = self._wall_seen
        if not (c.push_leave_wall and self._pushing()) or seen is None:
            return False
        if math.hypot(self.pose.x - seen[0], self.pose.y - seen[1]) > c.push_leave_radius:
            self._wall_seen = None
            return False
        lost = self._lost_at
        if c.push_leave_after_loss and (
            lost is None
            or math.hypot(self.pose.x - lost[0], self.pose.y - lost[1]) > c.push_leave_loss_radius
        ):
            return False  # no brick slipped out near here yet: the turn may well keep it
        if abs(wrap(self.pose.theta - seen[2] - math.pi)) > c.push_leave_angle:
            return False
        ahead = any(abs(ob.direction) < math.pi / 2 for ob in near)
        return not (ahead or self._blocked_beyond_brick())

    def _far_estimate(self, subject: str, rel: tuple[float, float]) -> bool:
        """Pushing, does the search drive to the subject's dead-reckoned estimate (e.g. the patch
        seen while the target was searched), as it lies beyond the camera's view range? No turn
        on the spot can show it from here, and a pushing turn is slow (and slips). Not once a
        drive there ended without the subject coming into view (blocked, wedged): the estimate
        is then given up, as a faced one is after ``recall_patience``."""
        c, track = self.config, self.tracks[subject]
        if not (c.push_go_far and self._pushing()) or self._seen(subject):
            return False
        if track.last_fix <= track.recall_given_up:
            return False
        ex, far = self._explore_attractor.get(subject), self.memory.far_edge()
        if ex is not None and ex.to_estimate:
            if ex.wander_left > 0:
                return True
            ex.to_estimate = False
            if math.hypot(*rel) > far:  # stopped short of it: it led where it cannot be seen from
                track.recall_given_up = track.last_fix
            return False
        return math.hypot(*rel) > far

    def _toward_estimate(self, subject: str, rel: tuple[float, float]) -> float:
        """A wander held on the estimate's bearing, until it lies within half the view range
        (then the search goes on as for a near estimate: faced, or the circle swept)."""
        c = self.config
        ex = self._explore_attractor.get(subject)
        bearing = math.atan2(rel[1], rel[0])
        if ex is None or not ex.to_estimate:
            ex = self._explore_attractor[subject] = Exploration(self.pose.theta)
            ex.start_wander(
                self.pose.theta,
                c,
                Attraction(self.pose.theta + bearing, 1.0, math.hypot(*rel), True),
            )
            ex.to_estimate = True
        ex.heading = self.pose.theta + bearing
        ex.wander_left = math.hypot(*rel) - 0.5 * self.memory.far_edge()
        side = math.copysign(1.0, bearing)
        if abs(bearing) > c.recall_facing and not self._free_to_turn(side):
            return -side * c.explore_strength  # the long way round, the brick kept free
        return c.memory_strength * math.sin(bearing)

    def _turn_done(self, ex: Exploration, subject: str) -> bool:
        """Does the turn on the spot end here, the wander starting?"""
        c = self.config
        # With the memory, a turn ends as soon as the floor around has been looked at (most of it
        # was, from the way here): only a full turn without it. A remembered sighting of what is
        # searched beyond view range ends it at once (no turn here can show it). A pushed brick
        # would be lost on a wander at fixed angles, and may slip out on any: pushing, the
        # search wanders only to the memory's pull, after a full turn to a nearer sighting, or
        # after memory_push_circles full turns to floor not looked at yet (slow turns on an arc
        # keep the brick; not before: the brick hides the view's middle, and a patch passed
        # close beside the robot on the way here was never in view though the floor around
        # counts as looked at, most of it far).
        if self._far_sighting_leads(subject):
            return True  # remembered out of view range: no turn here shows it, go there at once
        if self._pushing():
            return (
                ex.circles > 0
                and self._sighting_leads(subject)
                or ex.circles >= c.memory_push_circles
                and self._memory_pull(subject) is not None
            )
        return ex.circles > 0 or self._looked_around()

    def _memory_pull(self, subject: str) -> Attraction | None:
        """The scene memory's attractor for searching ``subject`` (direction, strength), at most
        once per tick; None with the memory off or nothing left to look at nearby."""
        if not self.config.memory:
            return None
        color = self.tracks[subject].color
        if self._searching != subject:
            self._searching = subject
            self._attraction = self.memory.attraction(self.pose, color, self._pushing())
        return self._attraction

    def _looked_around(self) -> bool:
        c = self.config
        return c.memory and self.memory.unexplored_around(self.pose) <= c.memory_turn_done

    def _sighting_leads(self, subject: str) -> bool:
        pull = self._memory_pull(subject)
        return pull is not None and pull.sighting

    def _far_sighting_leads(self, subject: str) -> bool:
        """A remembered sighting of ``subject`` leads the search and lies beyond the footprint's
        far edge (a nearer one not seen now may be stale: it is gone to after a full turn)."""
        c, color = self.config, self.tracks[subject].color
        if c.search_choice != "region":
            return False  # the first rule: a sighting is gone to after a full turn
        if not (c.memory and self.memory.sighting_at_least(color, c.memory_sighting_level)):
            return False  # (cheap: no attraction computed every tick of a turn)
        pull = self._memory_pull(subject)
        return pull is not None and pull.sighting and pull.distance > self.memory.far_edge()

    def _free_to_turn(self, side: float) -> bool:
        """May the robot turn toward ``side`` (+1 left, -1 right)? While pushing, not when an IR
        sensor on that side sees something near and the other side is clear: the brick between
        the fingers would sweep into it (and the arc the pushing turn drives pushes it there)."""
        if not self._pushing():
            return True
        c = self.config

        def near(s: float) -> bool:
            return any(
                ob.clearance <= c.push_side_clearance
                and c.push_side_from <= s * ob.direction <= c.push_side_to
                for ob in self._ir_hits()
            )

        return not near(side) or near(-side)

    def _blocked_beyond_brick(self) -> bool:
        """A front IR sensor sees past the pushed brick to something just beyond it (a wall): the
        pushing turn's forward arc would only press the brick against it."""
        c = self.config
        return any(
            ob.sensor in c.front_sensors
            and abs(ob.direction) <= c.push_side_from
            and ob.clearance <= c.push_side_clearance
            for ob in self._beyond_brick
        )

    def _wandering(self) -> bool:
        return any(ex.wander_left > 0 for ex in self._explore_attractor.values())

    def _lined_up_aim(self, relative: dict) -> tuple[float, float]:
        """Where to steer toward the target: with the ground already located, first to a point
        behind the target on the line from the ground, so the robot arrives facing the ground
        with the target ahead (no sharp turn with it between the fingers afterwards)."""
        t, g = relative["target"], relative["ground"]
        c = self.config
        wall = self._walls.lined_up_aim(self.pose, t)
        if wall is not None:
            return wall  # first out along the normal of what the target lies against
        if g is None or math.hypot(*t) < c.lineup_near:
            return t
        dx, dy = g[0] - t[0], g[1] - t[1]
        span = math.hypot(dx, dy)
        if span < 1e-6:
            return t
        w = (t[0] - c.lineup_distance * dx / span, t[1] - c.lineup_distance * dy / span)
        # Already behind the target (robot, target and ground nearly on one line): go straight.
        cos = (t[0] * dx + t[1] * dy) / (math.hypot(*t) * span)
        return t if cos > math.cos(c.lineup_angle) or math.hypot(*w) < c.lineup_reached else w

    def _worth_facing(self, subject: str, rel: tuple[float, float]) -> bool:
        """An earlier sighting is worth turning to until the robot has faced it for
        ``recall_patience`` without seeing the subject again (then the memory is stale)."""
        track = self.tracks[subject]
        if track.last_fix <= track.recall_given_up:
            return False
        if abs(math.atan2(rel[1], rel[0])) > self.config.recall_facing:
            track.facing_since = None
            return True
        if track.facing_since is None:
            track.facing_since = self.time
        if self.time - track.facing_since > self.config.recall_patience:
            track.recall_given_up = track.last_fix
            return False
        return True

    # -- path velocity -----------------------------------------------------------------------
    def _desired_speed(
        self, modes: ActiveModes, relative: dict, found: list, demand: float
    ) -> float:
        """Proportional to the distance still to go, slowed while the heading dynamics demands a
        fast turn: the robot first turns toward a subject off to the side, then drives; at a
        heading fixed point (facing the target, or sliding along an obstacle) it goes full speed."""
        c = self.config
        desired = None
        for ex in self._explore_attractor.values():
            if ex.wander_left > 0:
                desired = self._wander_speed(ex)
        for subject in modes.approach:
            rel = relative[subject]
            if rel is None:
                continue
            v = c.approach_gain * (math.hypot(*rel) - c.grasp_x)
            lining_up = self._walls.line_up_distance(rel) if subject == "target" else None
            if lining_up is not None:
                v = c.approach_gain * (lining_up - c.grasp_x)
            if subject == "ground" and self._ground_spot is not None:
                # To the spot seen to be ground: slows to a stop with the grasp point on it.
                v = c.approach_gain * (
                    math.hypot(*self.pose.to_robot(*self._ground_spot)) - c.grasp_x
                )
            elif subject == "ground":  # on until a spot of ground is sure
                v = max(v, c.ground_creep if self._ground_ahead is None else c.ground_inside_speed)
            desired = v if desired is None else min(desired, v)
        if desired is None:
            return 0.0
        desired *= math.exp(-0.5 * (demand / c.turn_slowdown) ** 2)
        desired = desired if desired < c.max_speed else c.max_speed  # min(max_speed, desired)
        desired = desired if desired > 0.0 else 0.0  # max(0.0, desired)
        if modes.avoid or self._wandering():
            cap = speed_cap(found, c)
            desired = cap if cap < desired else desired  # min(desired, cap)
        return desired

    # -- arm and gripper ---------------------------------------------------------------------
    def _arm_setpoint(self, modes: ActiveModes, dt: float) -> float:
        measured = self._gripper.arm if self._gripper is not None else None
        if self.arm is None:
            self.arm = measured if measured is not None and math.isfinite(measured) else 0.0
        if modes.arm_attractors:
            # Several attractors sum: the fixed point is their mean, reached exponentially.
            goal = sum(modes.arm_attractors) / len(modes.arm_attractors)
            rate = self.config.arm_rate * len(modes.arm_attractors)
            self._arm_goal = goal
        elif self._arm_goal is not None:
            # The neuron went off (e.g. a new goal reset the sequence) with the arm on its way:
            # finish the movement, or the arm would rest between up and down, a state no
            # perceptual neuron represents and no sequence starts from.
            goal, rate = self._arm_goal, self.config.arm_rate
        else:
            # Never commanded: hold where the arm is (no jump when a mode switches on later).
            if measured is not None and math.isfinite(measured):
                self.arm = min(1.0, max(0.0, measured))
            return self.arm
        self.arm = goal + (self.arm - goal) * math.exp(-rate * dt)
        return self.arm

    @staticmethod
    def _gripper_action(modes: ActiveModes) -> GripperAction:
        if len(modes.gripper) == 1:
            return "open" if "open" in modes.gripper else "close"
        return "hold"  # none, or open and close at once

    # -- one tick ----------------------------------------------------------------------------
    def step(
        self,
        *,
        dt: float,
        behaviors: Behaviors | None = None,
        detections: Detections | None = None,
        proximity: Proximity | None = None,
        odometry: Odometry | None = None,
        gripper: GripperState | None = None,
    ) -> MotionOutput:
        c = self.config
        dt = dt if isinstance(dt, int | float) and math.isfinite(dt) and dt > 0 else 0.0
        # min and max of two spelt out in the per-tick steps here: the builtins parse their
        # arguments, many times a comparison's cost (the same result, NaN included)
        dt = c.max_dt if c.max_dt < dt else dt  # min(dt, max_dt)
        self._dt = dt
        self.time += dt
        # A brick vision's selection field holds (hidden for a moment) is no new fix: its
        # bearing is as old as its last frame, and dead reckoning keeps the track better.
        detections = detections.current() if detections is not None else None
        self._take_inputs(dt, behaviors, detections, proximity, odometry, gripper)
        modes = self._resolved()
        if "ground" not in modes.approach | modes.pursue:
            self._ground_spot = None  # a spot belongs to one approach of the ground
        self._range_target_by_ir(detections)
        self._felt.forget_older_than(self.time - c.felt_memory)
        self._watch_stall(dt)
        self._watch_wedge(dt, modes)
        self._watch_pinned(dt)
        self._walls_near = self._note_walls()  # for a pushing search's turn (_leave_wall)
        relative = {s: t.relative(self.pose) for s, t in self.tracks.items()}
        self._watch_wall_approach(modes, relative)
        found = self._walls.relaxed(self._obstacles(modes, relative), relative["target"])

        self._searching, self._attraction = None, None
        demand = self._heading_rate(modes, relative, found)
        limit = c.push_turn_rate if self._pushing() else c.max_turn_rate
        rate = demand if demand < limit else limit  # max(-limit, min(limit, demand))
        self.turn_rate = rate if rate > -limit else -limit
        self._update_speed(modes, relative, found, demand, dt)
        self._count_wander(dt, found)
        left, right = self._wheels(self.speed, self.turn_rate)
        self._command = ((left + right) / 2, (right - left) / c.wheel_base)
        arm = self._arm_setpoint(modes, dt)
        return MotionOutput(
            (left, right),
            arm,
            self._gripper_action(modes),
            self._report(relative, modes),
            self._memory_due_now(modes),
        )

    def _resolved(self) -> ActiveModes:
        """The modes of the active labels (frozen: one result serves every tick they hold)."""
        labels = tuple(self._labels)
        if self._modes is None or self._modes[0] != labels:
            modes = resolve(labels, self.config.bindings)
            self._modes = (labels, modes, tuple(modes.labels()))
        return self._modes[1]

    def _mode_names(self, modes: ActiveModes) -> list[str]:
        """``modes.labels()``, kept with the modes resolved last."""
        kept = self._modes
        return list(kept[2]) if kept is not None and kept[1] is modes else modes.labels()

    def _update_speed(
        self, modes: ActiveModes, relative: dict, found: list, demand: float, dt: float
    ) -> None:
        """The forward speed, towards the desired one with time constant speed_tau (pushing: fast
        enough for the turn's arc; backing off: backwards, no turn), capped near obstacles."""
        c = self.config
        desired = self._desired_speed(modes, relative, found, demand)
        if self._pushing() and modes.moves and not self._blocked_beyond_brick():
            desired = max(desired, c.push_arc_radius * abs(self.turn_rate))
        if self.time < self._backing_until and modes.moves:
            desired, self.turn_rate = -c.backoff_speed, 0.0
        self.speed = desired + (self.speed - desired) * math.exp(-dt / c.speed_tau)
        if not modes.moves and abs(self.speed) < c.rest_speed:
            self.speed = 0.0  # at rest the wheels get exactly 0, not an endless exponential tail
        if c.hold_still and not modes.moves and modes.arm_attractors and self._holding():
            self.speed, self.turn_rate = 0.0, 0.0  # a held brick is set down where it is
        if modes.avoid or self._wandering():  # a hard cap: never coast into an obstacle
            cap = speed_cap(found, c)
            self.speed = cap if cap < self.speed else self.speed  # min(speed, cap)

    def _watch_stall(self, dt: float) -> None:
        """Driven but not moving, the brick (pushed, or carried) against something unseen (a
        post the IR reads weakly, dark or thin): remember it there as an obstacle, and back off
        a little, so the brick is no longer pressed against it and the turn away can sweep it
        free."""
        stalled = self._stall.update(self.time, self._view, self._command, dt)
        if stalled and (self._pushing() or self._holding()):
            c = self.config
            self._felt.feel(
                self.pose.to_odometry(c.grasp_x + c.object_half_depth + c.felt_beyond, 0.0),
                self.time,
            )
            self._backing_until = self.time + c.backoff_time

    def _watch_wedge(self, dt: float, modes: ActiveModes) -> None:
        """Driven or turned with the pushed brick but wedged (pressed into a wall or a post, the
        wheels slipping: odometry still counts travel): the IR sensors that see something
        besides the brick keep their clearances. Watched while a search wanders or an approach
        pushes toward a ground out of view, and, for turns only, whenever pushing (a turn that
        presses the brick into a wall, which no camera landmark shows: the pushed brick fills
        the view). The robot backs off as from a stall; a wander ends, its way
        counting as looked at (the memory pulls elsewhere); an approach's estimate of a ground
        out of view that led into the wall is wrong (a false sighting, odometry drifted by the
        slip): it is dropped and the ground searched for again (:meth:`_heading_rate`)."""
        c = self.config
        wandering = self._wandering()
        blind = not wandering and self._blind_approach(modes)
        pushing = self._pushing() and modes.moves and (wandering or blind or c.wedge_turns)
        # Driving along a wall keeps a side sensor's clearance too: outside a wander or a blind
        # approach only a turn counts (turning, every wall's clearance changes).
        watch, idle = (self._wedge, self._turn_wedge)
        if not (wandering or blind):
            watch, idle = idle, watch
        idle.reset()
        if not pushing:
            watch.reset()
            return
        view = self._ir_view
        if view is not None and not wandering:
            # only something near enough to press on: a reading just above the background
            # (ambient light) gives the curve's far end, the same clearance at every reading
            view = {k: v for k, v in view.items() if v[1] <= c.wedge_clearance}
        if not watch.update(self.time, view or None, self._command, dt):
            return
        if blind:
            self.tracks["ground"].aim = None
            self._lost.add("ground")
        for ex in self._explore_attractor.values():
            if ex.wander_left > 0:
                ex.wander_left, ex.heading, ex.turned = 0.0, self.pose.theta, 0.0
        self.memory.blocked(self.pose, c.grasp_x + c.object_half_depth - c.robot_radius)
        self._felt.feel(
            self.pose.to_odometry(c.grasp_x + c.object_half_depth + c.felt_beyond, 0.0), self.time
        )
        self._backing_until = self.time + c.backoff_time

    def _watch_wall_approach(self, modes: ActiveModes, relative: dict) -> None:
        """An approach of the target (not held or pushed): what it lies against is felt
        (approach.py); stuck, the robot backs off and approaches again."""
        c, rel = self.config, relative["target"]
        on = "target" in modes.approach and not (self._holding() or self._pushing())
        reached = self._target_reached(rel)
        if self._walls.update(self.pose, self._hits, rel if on else None, reached, self.time):
            self._backing_until = self.time + c.approach_backoff_time

    def _target_reached(self, target: tuple[float, float] | None) -> bool:
        """The target's centre at the grasp point (or touching the robot straight ahead); or,
        the object sensor on between the open fingers, at the grasp distance within the
        fingers' play (``pushed_offset_max``): a brick that slipped aside, as a wall pushed it,
        is between the fingers all the same (``approach_walls``)."""
        c = self.config
        if target is None:
            return False
        at = abs(target[0] - c.grasp_x) <= c.target_tolerance or self._target_touching
        if abs(target[1]) <= c.target_tolerance:
            return at
        return c.approach_walls and at and self._pushing() and abs(target[1]) <= c.pushed_offset_max

    def _watch_pinned(self, dt: float) -> None:
        """A search wandering without a brick, pinned between two things (it crept into a gap
        between a post and a wall narrower than itself; the wheels slip, odometry counts on): the
        IR sensors see something within ``wander_pinned_clearance`` on both sides and keep their
        clearances over ``wander_pinned_window`` while the commands drive. The wander ends, its
        way counts as looked at, and the robot backs out; the next wander leaves at a fixed angle
        when this one was memory-led. One wall alone (driving along it) is no pin."""
        c = self.config
        view = self._ir_view
        near = {
            math.copysign(1.0, d)
            for d, clear in (view or {}).values()
            if clear <= c.wander_pinned_clearance
        }
        if self._pushing() or not self._wandering() or (view is not None and len(near) < 2):
            self._pinned.reset()
            return
        if not self._pinned.update(self.time, view or None, self._command, dt):
            return
        for ex in self._explore_attractor.values():
            if ex.wander_left > 0:
                ex.wander_left, ex.escape = 0.0, ex.led
                ex.heading, ex.turned = self.pose.theta, 0.0
        self.memory.blocked(self.pose, 0.0)
        self._backing_until = self.time + c.backoff_time

    def _blind_approach(self, modes: ActiveModes) -> bool:
        """Approaching the ground by dead reckoning alone toward an estimate beyond the pushed
        brick's front: not in view for a while, no spot of it seen (a spot is a sighting of the
        floor under the brick's way, not an estimate). Wedged so, the estimate lies beyond what
        stops the brick; one at the brick or nearer (a patch's edge at a wall) is kept."""
        c, track = self.config, self.tracks["ground"]
        rel = track.relative(self.pose)
        return (
            "ground" in modes.approach
            and self._ground_spot is None
            and rel is not None
            and math.hypot(*rel) > c.grasp_x + c.object_half_depth + c.felt_beyond
            and self.time - track.last_fix > c.blind_after
        )

    def _memory_due_now(self, modes: ActiveModes) -> SceneMemoryState | None:
        """The scene memory's view, every ``memory_period`` (None between)."""
        if self.time < self._memory_due:
            return None
        self._memory_due = self.time + self.config.memory_period
        subject = self._searching or min(modes.explore - modes.pursue, default=None)
        if subject is not None and self._searching is None and self.config.memory:
            self._memory_pull(subject)  # shown, not acted on: no wander this tick
        if not self.show_memory:
            return None
        color = self.tracks[subject].color if subject is not None else None
        return self.memory.state(self.pose, self._attraction, color)

    def _wander_speed(self, ex: Exploration) -> float:
        """A wander's speed: memory-led at ``memory_speed``; pushing, or at fixed angles, at the
        explore speed (a faster push loses the brick on the turns)."""
        c = self.config
        return c.memory_speed if ex.led and not self._pushing() else c.explore_speed

    def _count_wander(self, dt: float, found: list) -> None:
        """A wander ends after its travel, or when blocked for ``wander_blocked_time``: slower
        than ``wander_slow`` of its own speed (the IR caps it near something in the way), or
        below ``wander_held`` of it while facing away from its heading without turning toward
        it, and not turning toward its heading (a turn counts only while it gets on, the
        heading error shrinking). A robot held between the heading's pull and an obstacle's push
        (creeping into a gap between a post and a wall) is so blocked: it backs off as from a
        stall, and after a memory-led wander the next leaves at a fixed angle. Pushing a brick,
        the rule stays as it was (slow below ``wander_slow`` of ``explore_speed``, a memory-led
        turn exempt): a stuck push is the wedge watch's, and backing would leave the brick."""
        c = self.config
        for ex in self._explore_attractor.values():
            if ex.wander_left <= 0:
                continue
            ex.wander_left -= max(0.0, self.speed) * dt
            error = abs(wrap(ex.heading - self.pose.theta))
            away, turning = error > c.memory_aligned, c.memory_aligned < error < ex.error
            ex.error = error
            speed, pushing = self._wander_speed(ex), self._pushing()
            if pushing:  # the wedge watch tells a stuck push; a turn with the brick is slow
                turning = ex.led and away
                slow = self.speed < c.wander_slow * c.explore_speed and not turning
                ex.blocked = ex.blocked + dt if slow else 0.0
            elif turning:
                pass  # neither blocked nor free yet
            elif self.speed < c.wander_slow * speed or away and self.speed < c.wander_held * speed:
                ex.blocked += dt
            else:
                ex.blocked = 0.0
            if ex.blocked > c.wander_blocked_time:
                ex.wander_left, ex.escape = 0.0, ex.led and not pushing
                if not pushing:  # backing would leave a pushed brick behind
                    self._backing_until = self.time + c.backoff_time
            if ex.wander_left <= 0:
                ex.heading, ex.turned = self.pose.theta, 0.0

    def _ir_hits(self) -> list[Obstacle]:
        """Every IR sensor that sees something, as obstacles (none before a reading)."""
        return self._hits

    def _obstacles(self, modes: ActiveModes, relative: dict) -> list:
        if not (modes.avoid or self._wandering()):
            return []
        known = []
        if relative["target"] is not None and "target" in (
            modes.avoid | modes.approach | modes.pursue
        ):
            known.append(relative["target"])
        if self._gripper is not None and self._gripper.object_present:
            known.append((self.config.grasp_x, 0.0))
            return unmask(self._ir_hits(), known, self.config) + self._bricks_in_the_way()
        return unmask(self._ir_hits(), known, self.config)

    def _bricks_in_the_way(self) -> list[Obstacle]:
        """Other bricks the camera sees and obstacles felt by a stall, while a brick is between
        the fingers: it hides them from the front IR sensors until they touch it, and a brick
        pushed into another pushes both. Clearance is measured from the front of the brick ahead
        (from the body to the side)."""
        c = self.config
        front = c.grasp_x + c.object_half_depth
        seen = list(self._other_bricks)
        for x, y, _ in self._felt.points:
            rx, ry = self.pose.to_robot(x, y)
            seen.append((math.atan2(ry, rx), math.hypot(rx, ry)))
        out = []
        for bearing, distance in seen:
            reach = c.robot_radius + (front - c.robot_radius) * max(0.0, math.cos(bearing)) ** 2
            out.append(Obstacle(SEEN_SENSOR, bearing, max(0.0, distance - reach)))
        return out

    def _wheels(self, v: float, omega: float) -> tuple[float, float]:
        half = omega * self.config.wheel_base / 2
        left, right = v - half, v + half
        peak = abs(right) if abs(right) > abs(left) else abs(left)  # max(|left|, |right|)
        if peak > self.config.max_wheel_speed:  # scale both: keeps the curvature
            scale = self.config.max_wheel_speed / peak
            left, right = left * scale, right * scale
        return left, right

    def _report(self, relative: dict, modes: ActiveModes) -> MotionState:
        # an unknown subject's fields as the message's defaults (its distance unknown, 0 rad)
        t, g = relative["target"], relative["ground"]
        # Seen, not assumed: the floor under the grasp point was ground when it was ahead.
        spot = None if self._ground_spot is None else self.pose.to_robot(*self._ground_spot)
        v, omega = self._command
        return MotionState(
            header=UNSTAMPED,
            target_distance=UNKNOWN_DISTANCE if t is None else math.hypot(*t),
            target_bearing=0.0 if t is None else math.atan2(t[1], t[0]),
            ground_distance=UNKNOWN_DISTANCE if g is None else math.hypot(*g),
            ground_bearing=0.0 if g is None else math.atan2(g[1], g[0]),
            target_reached=self._target_reached(t),
            ground_reached=spot is not None and self._on_spot(*spot),
            heading_rate=omega,
            speed=v,
            modes=self._mode_names(modes),
        )
