"""Parameters of the motion core. Defaults here; a TOML file may override any field and the
binding table (``[bindings]``, merged over ``bindings.toml``). Wrong fields fail with
:class:`MotionConfigError` naming the file, the field and what is allowed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec

from nad.bus_schemas.perception import AHEAD_HALF_WIDTH
from nad.bus_schemas.robot import (
    BODY_RADIUS,
    CAMERA_FORWARD,
    GRASP_X,
    IR_ANGLES_DEG,
    IR_CALIBRATION_MM,
    MAX_WHEEL_SPEED,
    WHEEL_BASE,
)
from nad.services.motion.binding import Binding, BindingError, default_bindings, parse_bindings
from nad.services.runtime.config_file import (
    FLOAT_MAX,
    Finite,
    Positive,
    ProblemError,
    decode,
    read_toml,
)

NonNegative = Annotated[float, msgspec.Meta(ge=0, le=FLOAT_MAX)]


class MotionConfigError(ValueError):
    """A motion configuration field is invalid; names the file, the field and what is allowed."""


class MotionConfig(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Motion control's parameters (robot geometry, limits, gains, sensor calibration), read from
    TOML and validated by msgspec."""

    # Robot (Khepera II).
    wheel_base: Positive = WHEEL_BASE  # m
    robot_radius: Positive = BODY_RADIUS  # m, half the body diameter
    # Limits, realistic for a Khepera driven at 45 ms ticks.
    max_speed: Positive = 0.10  # m/s, path velocity
    max_turn_rate: Positive = 2.0  # rad/s
    max_wheel_speed: Positive = 0.15  # m/s, each wheel (at most the robot's MAX_WHEEL_SPEED)
    max_dt: Positive = 0.5  # s; longer gaps (a stalled clock) integrate only this much
    # Path velocity: dv/dt = -(v - v_desired) / speed_tau.
    speed_tau: Positive = 0.15  # s
    rest_speed: Positive = 0.002  # m/s: with no locomotion behavior on, slower than this is 0
    approach_gain: Positive = 1.5  # 1/s: desired speed per metre still to go
    turn_slowdown: Positive = 1.0  # rad/s: desired speed falls as a Gaussian of the turn demanded
    # Heading direction: attractors.
    attractor_strength: Positive = 3.0  # lambda_tar, 1/s
    explore_rate: Finite = 1.2  # rad/s, counter-clockwise positive
    explore_lead: Finite = 0.5  # rad: the moving attractor starts this far ahead of the heading
    explore_strength: Positive = 3.0  # 1/s
    explore_speed: Positive = 0.06  # m/s while translating to look from elsewhere after a full turn
    explore_travel: Positive = 0.25  # m translated before turning again
    # A wander slower than wander_slow of its own speed, or than wander_held of it while it
    # faces away from its heading without turning toward it, for wander_blocked_time is blocked.
    wander_slow: Annotated[float, msgspec.Meta(gt=0.0, lt=1.0)] = 0.2
    wander_held: Annotated[float, msgspec.Meta(gt=0.0, lt=1.0)] = 0.5
    wander_blocked_time: Positive = 1.0  # s
    # Pinned (core._watch_pinned): IR hits this near on both sides, still over the window.
    wander_pinned_clearance: Positive = 0.02  # m
    wander_pinned_window: Positive = 2.0  # s
    seen_timeout: Positive = 0.5  # s a subject counts as seen after its last visual fix
    recall_facing: Positive = 0.25  # rad: exploring faces a remembered subject this closely ...
    recall_patience: Positive = 1.5  # s ... and for this long before it sweeps the circle again
    # Heading direction: obstacle repellers (one per IR sensor).
    repeller_strength: Positive = 20.0  # 1/s at zero clearance (beta_1)
    repeller_decay: Positive = 0.03  # m: strength falls as exp(-clearance / decay) (beta_2)
    sensor_half_width: Positive = 0.35  # rad: half the angular width of an IR sensor's view
    tie_break: Finite = 0.05  # share of the repeller strength that turns left when repellers cancel
    ir_floor: Annotated[int, msgspec.Meta(ge=0, le=1023)] = (
        70  # readings at or below this are background (ambient background is 20-50 with noise)
    )
    ir_curve: Annotated[tuple[tuple[NonNegative, NonNegative], ...], msgspec.Meta(min_length=2)] = (
        IR_CALIBRATION_MM  # reading -> distance
    )
    sensor_angles_deg: Annotated[tuple[Finite, ...], msgspec.Meta(min_length=1)] = (
        IR_ANGLES_DEG  # used when Proximity lacks angles
    )
    front_sensors: tuple[int, ...] = (1, 2, 3, 4)  # indices that cap the speed
    stop_clearance: Positive = 0.010  # m from the body: speed cap reaches zero
    slow_clearance: Positive = 0.05  # m: speed cap starts falling
    ir_range_bearing: Positive = 0.3  # rad: a target at the image bottom this close to straight
    # ahead is ranged by the front IR sensors within this angle of their axes
    mask_radius: Positive = (
        0.03  # m: an IR hit this close to the target or held brick is that brick
    )
    # Grasp geometry (the gripper's ideal grasp point) and the reached criteria.
    grasp_x: Positive = GRASP_X  # m ahead of the robot's centre
    target_tolerance: Positive = 0.012  # m, forward and lateral
    object_half_depth: Positive = 0.0125  # m: vision's lower edge -> brick centre
    ground_margin: Positive = 0.10  # m the grasp point must be past the patch's near edge (0.07 left pushed bricks on a corner)
    # m driven with the ground seen ahead (vision's strip, AHEAD_DISTANCE from the centre) until
    # the strip's floor point counts as a spot of ground: it is then this far inside the patch.
    ground_run: Positive = 0.02
    # m behind the strip's newest row that a spot set again (the first one missed) goes: the
    # strip covered that floor as ground on the way (up to ground_run of it), while its newest
    # row, one image row, may lie on the patch's far edge (a spot set there left a delivered
    # brick 2 mm outside). The first spot is the newest row, ground_run past the near edge.
    spot_inset: Positive = 0.01
    # The ground is reached when the grasp point is on that spot: up to spot_tolerance short of
    # it (floor the strip saw on the way in), spot_overshoot beyond it, and so little to the side
    # that a brick between the fingers (up to 12.5 mm off the axis) stands on the floor the strip
    # saw (AHEAD_HALF_WIDTH = 20 mm to each side).
    spot_tolerance: Positive = 0.008
    spot_overshoot: Positive = 0.002
    spot_lateral_tolerance: Positive = 0.005
    # A spot seen by the strip ahead is ground across its whole width (AHEAD_HALF_WIDTH to each
    # side): the brick's centre may be anywhere on it but this close to its ends (odometry and
    # the pushed brick's offset are measured, not exact).
    spot_strip_margin: Positive = 0.005
    ahead_half_width: Positive = AHEAD_HALF_WIDTH
    # A pushed brick's offset from the gripper's axis is measured from its image angle (camera
    # this far ahead of the centre) and taken at most this large (the fingers' play).
    camera_forward: float = CAMERA_FORWARD
    pushed_offset_max: Positive = 0.02
    # Frames in a row the ground must flank a pushed brick on the image's bottom row (vision's
    # Detection.under) before the floor under the brick counts as ground.
    under_frames: Annotated[int, msgspec.Meta(ge=1, le=1000)] = 4
    ground_ahead_gap: Positive = (
        0.2  # s without the ground seen ahead before that run counts as broken
    )
    ground_inside_speed: Positive = 0.04  # m/s, straight on while the ground is seen ahead
    ground_creep: Positive = 0.02  # m/s: the least approach speed toward the ground until reached
    # Lining up: with the ground located, the target is approached from the side away from it.
    lineup_distance: Positive = 0.10  # m behind the target, on the line from the ground
    lineup_angle: Positive = 0.5  # rad: robot-target-ground this close to a line counts as lined up
    lineup_reached: Positive = 0.03  # m from the line-up point: now straight to the target
    lineup_near: Positive = 0.09  # m: a target this close is approached directly
    # Pushing a brick (arm down, fingers open, the object sensor on): turning on the spot lets
    # the brick slide out along a finger, so turns are slower and drive forward on an arc,
    # which keeps the brick pressed against the palm.
    push_turn_rate: Positive = 0.6  # rad/s
    # A pushing turn's real share of the odometry's turn (heading.py: the brick's friction holds
    # the turn back, the wheels slip; the simulator's: 0.4-0.7), measured by the camera: landmarks' bearing changes over
    # frames that turned at least push_gain_frame_turn (landmarks whose area changed by more than
    # push_gain_area_change of it between frames are cut by the image's side: not taken),
    # summed over push_gain_window of odometry turn; the gain relaxes to each such measurement
    # (clipped to push_gain_min..max) by push_gain_rate, from push_turn_gain.
    # Off by default: over 186 windows of 0.5 rad of pushing turn in four large-arena runs the
    # camera's gain came out at a median 0.35 while the robot really turned 0.47 of the
    # odometry (the ground truth), so the learned heading lagged the real turn, and a
    # pushing search's sweep (0.8 push_turn_rate x gain) crawled: one turn took a minute.
    # The prior (push_turn_gain) alone is within 0.05 of the truth there.
    push_turn_learn: bool = False
    push_turn_gain: Annotated[float, msgspec.Meta(gt=0.0, le=2.0)] = 0.5
    push_gain_turn_rate: Positive = 0.1  # rad/s: slower pushing turns are taken as counted
    push_gain_frame_turn: Positive = 0.01  # rad
    push_gain_area_change: Positive = 0.1
    push_gain_window: Positive = 0.5  # rad
    push_gain_rate: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] = 0.5
    push_gain_min: Annotated[float, msgspec.Meta(gt=0.0, le=2.0)] = 0.2
    push_gain_max: Annotated[float, msgspec.Meta(gt=0.0, le=2.0)] = 1.2
    push_arc_radius: Positive = 0.025  # m: path velocity at least this times |turn rate|
    # While pushing, searching turns away from a side where an IR sensor between push_side_from
    # and push_side_to (rad off the heading) sees something within push_side_clearance.
    push_side_clearance: Positive = 0.08  # m from the body
    push_side_from: Positive = 0.3
    push_side_to: Positive = 2.0
    # Stalls: over stall_window, with commands that turned at least stall_turn or drove at least
    # stall_travel, no landmark in view moved more than stall_bearing / stall_distance. A
    # pushing robot then backs off at backoff_speed for backoff_time.
    stall_window: Positive = 1.0  # s
    stall_bearing: Positive = 0.01  # rad
    stall_distance: Positive = 0.004  # m
    stall_turn: Positive = 0.3  # rad
    stall_travel: Positive = 0.02  # m
    # A target driven at for a stall window whose front IR reading rose by less than this
    # share touches the robot: reached, whatever distance its reading gives (a dark brick).
    touch_rise: Positive = 0.05
    backoff_time: Positive = 0.8  # s
    backoff_speed: Positive = 0.03  # m/s
    felt_beyond: Positive = 0.01  # m beyond the brick's front: where a stall leaves an obstacle
    felt_memory: Positive = 30.0  # s a felt obstacle repels
    # An approach of the ground pushing a brick counts as blind (a dead-reckoned estimate) once
    # the ground was last seen this long ago; wedged blind, the estimate is dropped and searched.
    blind_after: Positive = 2.0  # s
    # The IR hits a pushing turn or a blind approach watches for a wedge: this near the body.
    wedge_clearance: Positive = 0.08  # m
    # Watch pushing turns for a wedge in every mode (off: only wanders and blind approaches).
    # On since the pushing search drives to far estimates and the turn gain (heading.py): with
    # them, committed push arena gen-1-0055 wedged a turn at a wall for good (docs/evaluation.md).
    wedge_turns: bool = True
    # Approaching a target against a wall, in a corner or beside a post (approach.py).
    approach_walls: bool = True  # off: the approach as before (no line-up, relaxing, backing)
    # IR hits nearer than approach_hit_clearance, from sensors whose cone does not hold the
    # target, within approach_wall_radius of a target at most approach_wall_range away, are
    # kept approach_hit_memory s: what the target lies against. approach_wall_points of them
    # give its line (principal axis; spread below approach_wall_spread: a post, away from it).
    approach_hit_clearance: Positive = 0.06  # m (the IR curve is steep and sure this near)
    approach_wall_radius: Positive = 0.10  # m around the target's centre
    approach_wall_range: Positive = 0.30  # m from the robot's centre
    approach_hit_memory: Positive = 10.0  # s
    approach_wall_points: Annotated[int, msgspec.Meta(ge=2, le=400)] = 4
    approach_wall_spread: Positive = 0.01  # m, rms along the principal axis
    # The target lies against something when one of those hits is this near its centre (the
    # generator's free bricks keep 8 cm: the fingers fit round them, no line-up needed).
    approach_touch_radius: Positive = 0.07  # m
    # Line-up: steer at a point approach_standoff out along the normal until the robot is within
    # approach_lineup_angle of that line (then straight in; it stays so up to + hysteresis).
    approach_standoff: Positive = 0.11  # m from the target's centre (grasp_x + 5 cm)
    approach_lineup_angle: Positive = 0.5  # rad
    approach_lineup_hysteresis: NonNegative = 0.3  # rad
    # Within approach_relax_range of the target, a hit not nearer than its near face (less
    # approach_relax_margin) repels by 1 - exp(-(angle to the target)^2 / (2 width^2)).
    # Only for a target that lies against something (a normal found), or always when true (on
    # free bricks too, committed push arenas gen-1-0055 and gen-1-0061 failed).
    approach_relax_target: bool = False
    approach_relax_range: Positive = 0.20  # m from the robot's centre
    approach_relax_margin: NonNegative = 0.01  # m
    approach_relax_width: Positive = 0.35  # rad (an IR sensor's half-width)
    # Stuck: the target's estimate still (approach_stuck_move, approach_stuck_turn) for
    # approach_stuck_window while approached and not reached: back off approach_backoff_time.
    approach_stuck_window: Positive = 3.0  # s
    approach_stuck_move: Positive = 0.005  # m
    approach_stuck_turn: Positive = 0.05  # rad
    approach_backoff_time: Positive = 1.5  # s at backoff_speed (4.5 cm)
    # With no locomotion behaviour on while the arm moves with a brick held (dropTarget sets
    # it down), the wheels stop at once instead of speed_tau's tail (it crept ~4 mm). Not at
    # the grasp: that tail seats a brick between the open fingers (a pushed one slipped out).
    hold_still: bool = True
    # Scene memory (scene_memory.py): the looked field L and the sighting fields S_c over floor
    # cells in the odometry frame, dL/dt = -L / memory_tau + F (1 - L) / look_tau under the
    # camera's footprint F. Searching, the wander heading follows its attractor.
    memory: bool = True  # off: the wander leaves at fixed angles, as before the memory
    memory_cell: Positive = 0.05  # m, side of a cell
    memory_extent: Positive = 3.0  # m from the odometry origin the grid covers (each way)
    memory_tau: Positive = 60.0  # s: a looked-at cell or a sighting decays to 1/e in this time
    look_tau: Positive = 0.2  # s: a cell under the footprint is looked at within this time
    look_range: Positive = 1.0  # m: the footprint's far edge at most (detections beyond are kept)
    memory_clear_margin: Positive = 0.3  # m: sightings fade only this far inside the footprint
    memory_patch_depth: Positive = 0.05  # m: a patch is sighted this far beyond its near edge
    memory_radius: Positive = 2.0  # m: floor farther than this does not attract
    memory_reach: Positive = 0.8  # m: a cell's pull falls as exp(-distance / memory_reach)
    shadow_clearance: Positive = 0.03  # m: an IR hit this near marks the floor behind it looked at
    shadow_half_angle: Positive = 0.15  # rad, half the cone behind such a hit
    # The brick between the fingers (pushed or held) casts no shadow: its IR hit at 1 cm marked
    # the floor ahead looked at out to memory_radius, and a pushing turn swept that cone round
    # the whole circle (a patch 1.1 m off, never in view, counted as looked at). Off: as before.
    shadow_mask_brick: bool = True
    memory_min_pull: Positive = 0.05  # resultant below this share of the total: nothing attracts
    memory_sighting_level: Positive = 0.1  # a sighting this strong of the searched colour leads
    memory_strength: Positive = 3.0  # 1/s, strength of the memory's heading attractor
    memory_aligned: Positive = 0.5  # rad: a wander turning toward the attractor is not blocked
    memory_travel: Positive = 0.5  # m a memory-led wander translates before turning again
    memory_speed: Positive = 0.10  # m/s of a memory-led wander (it drives to floor not seen yet)
    # A turn on the spot ends before the full circle once this share of the floor in view range
    # around the robot, or less, is still unexplored: the wander leaves at once.
    memory_turn_done: Positive = 0.15
    # A pushing search turning on the spot beside a wall (an IR hit other than the brick within
    # push_leave_clearance, seen while pushing within push_leave_radius of here) leaves it:
    # facing away from it (within push_leave_angle), nothing near ahead, it pushes the brick
    # push_leave_travel straight on and turns there (core.py).
    push_leave_wall: bool = True
    push_leave_clearance: Positive = 0.08  # m from the body
    push_leave_radius: Positive = 0.1  # m: a wall seen farther from here is forgotten
    # Only where a pushed brick slipped out before (within push_leave_loss_radius): a turn
    # beside a post or a wall often keeps its brick (it turns away from the near side).
    push_leave_after_loss: bool = True
    push_leave_loss_radius: Positive = 0.2  # m
    push_leave_angle: Positive = 0.5  # rad
    push_leave_travel: Positive = 0.3  # m
    # Pushing, a search whose subject has a dead-reckoned estimate beyond the footprint's far
    # edge (the patch seen while the target was searched) drives there at once (core.py).
    push_go_far: bool = True
    # full turns of the robot (heading.py; the 2 of before were counted by the slipping odometry:
    # about one real turn)
    memory_push_circles: Annotated[int, msgspec.Meta(ge=1, le=10)] = 1  # see core._explore_rate
    # Which unexplored floor a wander goes to (search.py): "region", the sector of bearing
    # (search_sectors of them) whose memory-weighted floor, times exp(-|turn| / turn scale), is
    # largest, and a remembered sighting beyond view range gone to at once; "resultant" (the
    # default), the resultant direction of all the floor around, the first rule. "region" cut
    # the search's failures in large arenas but cost 2 of the 100 committed 1 x 1 m push runs
    # (their paths met walls the approach does not get a brick off: docs/evaluation.md).
    search_choice: Literal["region", "resultant"] = "resultant"
    # The same choice for a pushing search (a brick between the open fingers). "region" there:
    # with the brick's shadow masked (shadow_mask_brick), the hull rule keeps a pushing search
    # near a wall from the floor beyond it (docs/evaluation.md, "Pushing off walls").
    push_search_choice: Literal["region", "resultant"] = "region"
    search_sectors: Annotated[int, msgspec.Meta(ge=3, le=72)] = 12
    search_turn_scale: Positive = 3.0  # rad: a turn toward a region costs exp(-|turn| / this)
    search_push_turn_scale: Positive = 1.5  # rad, the same with a brick (turns at push_turn_rate)
    # Unexplored floor farther than search_hull_margin outside the convex hull of the floor known
    # to be the arena's (where the robot was, where it saw something) weighs search_outside of
    # its weight (beyond a wall, likely); no hull before it spans search_hull_area.
    search_hull_margin: Positive = 0.3  # m
    search_outside: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)] = 0.25
    search_hull_area: Positive = 0.1  # m^2
    memory_period: Positive = 0.5  # s between published views of the memory (motion/memory)
    memory_shown_cell: Positive = 0.10  # m, cell of the published grid
    memory_shown_sightings: Annotated[int, msgspec.Meta(ge=0, le=2000)] = 200
    # Arm set-point: da/dt = -arm_rate * (a - attractor).
    arm_rate: Positive = 4.0  # 1/s
    # Checked by parse_bindings, not by msgspec: it merges over bindings.toml with its own messages.
    bindings: dict[str, Binding] = msgspec.field(default_factory=default_bindings)

    @property
    def sensor_angles(self) -> tuple[float, ...]:
        return tuple(math.radians(a) for a in self.sensor_angles_deg)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> MotionConfig:
        return _parse(data, source)


def load_motion_config(path: str | Path | None) -> MotionConfig:
    """The defaults, overridden by the TOML file at ``path`` (if given)."""
    if path is None:
        return MotionConfig()
    return _parse(read_toml(path, MotionConfigError), str(path))


def _parse(data: Any, source: str) -> MotionConfig:
    if not isinstance(data, dict):
        raise MotionConfigError(f"{source}: expected a table at the top level")
    fields = {k: v for k, v in data.items() if k != "bindings"}
    try:
        config = decode(fields, MotionConfig)
    except ProblemError as err:
        p = err.problem
        if p.kind == "unknown":
            raise MotionConfigError(
                f"{source}: unknown field {p.field!r}; allowed: {p.allowed}"
            ) from None
        raise MotionConfigError(
            f"{source}: field {p.field!r} is {p.value!r}; allowed: {p.allowed}"
        ) from None
    if "bindings" in data:
        try:
            bindings = parse_bindings(data["bindings"], source)
        except BindingError as err:
            raise MotionConfigError(str(err)) from None
        config = msgspec.structs.replace(config, bindings={**default_bindings(), **bindings})
    # Rules across fields, which msgspec's per-field constraints cannot say.
    if config.max_wheel_speed > MAX_WHEEL_SPEED:
        raise MotionConfigError(
            f"{source}: field 'max_wheel_speed' is {config.max_wheel_speed}; allowed: "
            f"up to the robot's top wheel speed, {MAX_WHEEL_SPEED:g} m/s"
        )
    if config.push_gain_min > config.push_gain_max:
        raise MotionConfigError(f"{source}: field 'push_gain_min' must not exceed 'push_gain_max'")
    if config.slow_clearance <= config.stop_clearance:
        raise MotionConfigError(f"{source}: field 'slow_clearance' must exceed 'stop_clearance'")
    if any(not 0 <= i < len(config.sensor_angles_deg) for i in config.front_sensors):
        raise MotionConfigError(
            f"{source}: field 'front_sensors' holds indices outside "
            f"0..{len(config.sensor_angles_deg) - 1}"
        )
    curve = config.ir_curve
    if any(b[0] <= a[0] or b[1] >= a[1] for a, b in zip(curve, curve[1:], strict=False)):
        raise MotionConfigError(
            f"{source}: field 'ir_curve' is {data['ir_curve']!r}; allowed: "
            "[[mm, reading], ...] with mm increasing and readings decreasing"
        )
    return config
