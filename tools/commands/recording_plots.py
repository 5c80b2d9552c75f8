"""Paper-style figures from the decoded messages of a recording (``nad plot``).

Pure functions: messages in, arrays / images / PNG files out; no bus, no file reading. Times are
seconds since ``t0_ns`` (the recording's first stamp), taken from each message's ``header.stamp``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nad.bus_schemas import (  # noqa: E402
    Behaviors,
    GoalStatus,
    NeuralFields,
    OrgState,
    Pose2D,
    SceneMemoryState,
    SimTruth,
)
from nad.services.organization.plots import time_course  # noqa: E402
from nad.sim.colors import BGR, shade  # noqa: E402
from nad.sim.geometry import rectangle  # noqa: E402
from nad.sim.render import INK, MARGIN, top_down  # noqa: E402
from nad.sim.robot import BODY_RADIUS  # noqa: E402
from nad.sim.world import Commands, World  # noqa: E402

DPI = 90
GANTT_WIDTH_IN = 10.0
GANTT_BASE_IN = 1.6  # title, time axis and margins
GANTT_ROW_IN = 0.3  # one motor neuron
GOAL_STYLE = {
    "active": ("tab:green", ":"),
    "reached": ("tab:red", "--"),
    "cancelled": ("tab:gray", "-."),
}
TRAJECTORY_SCALE = 600.0  # px per m, as sim/render's default
ROBOT_START = (180, 60, 160)  # the trajectory colour top_down uses


# -- extraction ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class MotorRow:
    """One motor neuron that was on at least once: its on-periods as (start, end) seconds."""

    index: int
    label: str
    periods: tuple[tuple[float, float], ...]

    @property
    def on_time(self) -> float:
        return sum(end - start for start, end in self.periods)


def on_periods(behaviors: Iterable[Behaviors], t0_ns: int = 0) -> list[MotorRow]:
    """Rows for exactly the motor neurons that appear in some ``Behaviors.active``, by index.

    A neuron listed in a message is on from that message's stamp to the stamp of the next message
    that does not list it; one still on in the last message stays on for one more typical tick.
    """
    msgs = sorted(behaviors, key=lambda b: (b.header.stamp, b.step))
    if not msgs:
        return []
    stamps = [b.header.stamp for b in msgs]
    gaps = np.diff(stamps)
    tick = int(np.median(gaps)) if len(gaps) else 0
    end_ns = stamps[-1] + tick
    labels: dict[int, str] = {}
    opened: dict[int, int] = {}
    periods: dict[int, list[tuple[float, float]]] = {}

    def close(index: int, at_ns: int) -> None:
        start = opened.pop(index)
        periods.setdefault(index, []).append(((start - t0_ns) / 1e9, (at_ns - t0_ns) / 1e9))

    for msg in msgs:
        now = {a.index for a in msg.active}
        for a in msg.active:
            labels.setdefault(a.index, a.label)
            opened.setdefault(a.index, msg.header.stamp)
        for index in [i for i in opened if i not in now]:
            close(index, msg.header.stamp)
    for index in list(opened):
        close(index, end_ns)
    return [MotorRow(i, labels[i], tuple(periods[i])) for i in sorted(periods)]


@dataclass(frozen=True)
class GoalEvent:
    """A goal status change, at its time from the start of the recording."""

    time: float
    goal: str
    state: str
    step: int


def goal_events(statuses: Iterable[GoalStatus], t0_ns: int = 0) -> list[GoalEvent]:
    return sorted(
        (GoalEvent((s.header.stamp - t0_ns) / 1e9, s.goal, s.state, s.step) for s in statuses),
        key=lambda e: e.time,
    )


@dataclass
class NeuronHistory:
    """u and m per OrgState (rows in step order); messages of another length are left out."""

    u: np.ndarray
    m: np.ndarray
    steps: list[int]
    skipped: int = 0


def neuron_history(states: Iterable[OrgState]) -> NeuronHistory | None:
    ordered = sorted(states, key=lambda s: s.step)
    if not ordered:
        return None
    n = len(ordered[0].u)
    kept = [s for s in ordered if len(s.u) == n and len(s.m) == n]
    return NeuronHistory(
        np.array([s.u for s in kept], dtype=float),
        np.array([s.m for s in kept], dtype=float),
        [s.step for s in kept],
        skipped=len(ordered) - len(kept),
    )


def task_label(scenario: str, fallback: str = "") -> str:
    """'task1a' -> '1A' (the paper's naming: digits and a letter); any other name is kept as it is."""
    name = Path(scenario).stem if scenario else fallback
    found = re.fullmatch(r"task(\d+[a-zA-Z]?)", name)
    return found.group(1).upper() if found else name


def figure_prefix(scenario: str) -> str:
    """File name prefix of a scenario's figures: 'task1a' -> 'task1A' (the paper's naming), any
    other scenario its own name ('h1_distractor')."""
    label, name = task_label(scenario), Path(scenario).stem
    return name if label == name else f"task{label}"


# -- Figs. 6-13: time courses ------------------------------------------------------------------


def time_course_figures(history: NeuronHistory, task: str, out_dir: Path) -> list[Path]:
    """Motivation m and activation u of every neuron (Table 1 numbering) over the time steps."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        time_course(
            history.m, f"Motivational neural excitation in task {task}", out_dir / "motivation.png"
        ),
        time_course(
            history.u, f"Behavioral neural excitation in task {task}", out_dir / "activation.png"
        ),
    ]


# -- motor sequence ----------------------------------------------------------------------------


def gantt_figsize(n_rows: int) -> tuple[float, float]:
    return GANTT_WIDTH_IN, GANTT_BASE_IN + GANTT_ROW_IN * max(n_rows, 3)


def gantt_figure(
    rows: Sequence[MotorRow],
    events: Sequence[GoalEvent],
    out: Path,
    title: str,
    duration: float | None = None,
) -> Path:
    """One row per motor neuron ("number label", Table 1 order top-down), bars for its on-periods,
    vertical lines for goal set / reached / cancelled."""
    fig, ax = plt.subplots(figsize=gantt_figsize(len(rows)))
    colors = plt.get_cmap("tab10")
    for k, row in enumerate(rows):
        ax.broken_barh([(s, e - s) for s, e in row.periods], (k - 0.38, 0.76), color=colors(k % 10))
    ax.set_yticks(range(len(rows)), [f"{r.index} {r.label}" for r in rows], fontsize=8)
    ax.set_ylim(max(len(rows), 1) - 0.5, -0.5)
    end = max(
        [duration or 0.0] + [e for r in rows for _, e in r.periods] + [e.time for e in events]
    )
    ax.set_xlim(0.0, end if end > 0 else 1.0)
    shown: set[str] = set()
    for event in events:
        color, style = GOAL_STYLE.get(event.state, ("black", "-"))
        label = f"goal {event.state}" if event.state not in shown else None
        shown.add(event.state)
        ax.axvline(event.time, color=color, linestyle=style, linewidth=1.5, label=label)
        ax.annotate(
            f"{event.goal} {event.state}\n(step {event.step})",
            (event.time, 0),
            xycoords=("data", "axes fraction"),
            xytext=(3, 3),
            textcoords="offset points",
            fontsize=7,
            color=color,
        )
    if not rows:
        ax.text(
            0.5, 0.5, "no motor neuron was active", transform=ax.transAxes, ha="center", va="center"
        )
    if shown:
        ax.legend(loc="upper right", fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("motor neuron")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


# -- scene memory ----------------------------------------------------------------------------


def memory_at(
    states: Sequence[SceneMemoryState], t0_ns: int, at: float | None
) -> SceneMemoryState | None:
    """The memory's view published last at or before ``at`` s after the start (None: the last)."""
    if not states:
        return None
    if at is None:
        return states[-1]
    before = [m for m in states if (m.header.stamp - t0_ns) / 1e9 <= at]
    return before[-1] if before else states[0]


def memory_figure(m: SceneMemoryState, out: Path, title: str, t: float) -> Path:
    """The scene memory as a map in the odometry frame: the looked field in grey, sightings as
    dots in their colour (paler: older), the robot and the memory's attraction as arrows."""
    fig, ax = plt.subplots(figsize=(6.0, 5.2))
    if m.cols and m.rows:
        grid = np.asarray(m.looked, dtype=float).reshape(m.rows, m.cols) / 100
        extent = (
            m.origin_x,
            m.origin_x + m.cols * m.cell,
            m.origin_y,
            m.origin_y + m.rows * m.cell,
        )
        image = ax.imshow(grid, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1)
        fig.colorbar(image, ax=ax, label="looked at (L)")
    for color in sorted({s.color for s in m.sightings}):
        seen = [s for s in m.sightings if s.color == color]
        rgb = BGR.get(color, (0, 0, 0))[::-1]
        ax.scatter(
            [s.x for s in seen],
            [s.y for s in seen],
            s=24,
            label=color,
            color=[(*(v / 255 for v in rgb), max(0.2, s.level)) for s in seen],
            edgecolors="black",
            linewidths=0.4,
        )
    ax.arrow(
        m.x,
        m.y,
        0.08 * math.cos(m.theta),
        0.08 * math.sin(m.theta),
        width=0.012,
        color="tab:orange",
        label="robot (odometry)",
    )
    if m.attracting:
        length = 0.1 + 0.3 * m.pull
        ax.arrow(
            m.x,
            m.y,
            length * math.cos(m.attraction),
            length * math.sin(m.attraction),
            width=0.006,
            color="tab:red",
            label=f"attraction (pull {m.pull:.2f})",
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x, odometry frame (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"{title} at t = {t:.1f} s" + (f", searching {m.searching}" if m.searching else "")
    )
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


# -- vision's selection fields -----------------------------------------------------------------

FIELD_RANGE = 4.0  # activation shown from -FIELD_RANGE (blue) to +FIELD_RANGE (red)


def field_history(
    messages: Iterable[NeuralFields], t0_ns: int = 0
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Per colour: (times s, activation [time, node], input [time, node], held [time]), in time
    order; frames before a colour's field existed are left out, as are other field sizes."""
    rows: dict[str, list] = {}
    for msg in sorted(messages, key=lambda m: m.image_stamp):
        t = (msg.image_stamp - t0_ns) / 1e9
        for f in msg.fields:
            rows.setdefault(f.color, []).append((t, f.activation, f.input, f.held))
    out = {}
    for color, entries in rows.items():
        n = len(entries[-1][1])
        kept = [e for e in entries if len(e[1]) == n]
        out[color] = (
            np.array([e[0] for e in kept]),
            np.array([e[1] for e in kept]),
            np.array([e[2] for e in kept]),
            np.array([e[3] for e in kept]),
        )
    return out


def selection_fields_figure(
    messages: Sequence[NeuralFields], out: Path, title: str, t0_ns: int = 0
) -> Path:
    """One panel per brick colour: activation over visual angle (left of the view at the top)
    against time, as the dynamic field figures of the literature draw it; the threshold u = 0
    as a black contour, the input (pixels of the colour) as a grey one, held periods marked."""
    history = field_history(messages, t0_ns)
    first, step = messages[-1].first_angle, messages[-1].step
    fig, axes = plt.subplots(
        max(len(history), 1), 1, figsize=(10, 1.2 + 1.9 * max(len(history), 1)), squeeze=False
    )
    image = None
    for ax, (color, (t, u, s, held)) in zip(axes[:, 0], sorted(history.items()), strict=False):
        n = u.shape[1]
        top, bottom = math.degrees(first - step / 2), math.degrees(first + (n - 0.5) * step)
        extent = (float(t[0]), float(t[-1]) if len(t) > 1 else float(t[0]) + 1e-3, bottom, top)
        image = ax.imshow(
            u.T,
            aspect="auto",
            origin="upper",
            extent=extent,
            cmap="RdBu_r",
            vmin=-FIELD_RANGE,
            vmax=FIELD_RANGE,
            interpolation="nearest",
        )
        angles = np.degrees(first + np.arange(n) * step)
        if len(t) > 1:
            ax.contour(t, angles, u.T, levels=[0.0], colors="black", linewidths=0.8)
            if s.max() > 0:
                ax.contour(t, angles, s.T, levels=[1e-3], colors="0.45", linewidths=0.5)
        for k in np.flatnonzero(np.diff(np.concatenate(([0], held.astype(int), [0]))) == 1):
            end = k + int(np.argmin(held[k:])) if not held[k:].all() else len(held) - 1
            ax.axvspan(t[k], t[min(end, len(t) - 1)], ymin=0.93, ymax=1.0, color="black")
        ax.set_ylabel(f"{color}\nangle (deg)")
    if not history:
        axes[0, 0].text(
            0.5,
            0.5,
            "no field was ever active",
            ha="center",
            va="center",
            transform=axes[0, 0].transAxes,
        )
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].set_title(title)
    if image is not None:
        fig.colorbar(image, ax=axes[:, 0].tolist(), label="activation u", fraction=0.03, pad=0.01)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


# -- top-down trajectory -----------------------------------------------------------------------


@dataclass
class BrickTrack:
    """A brick's path through a recording, for the trajectory plot."""

    name: str
    color: str
    size: float
    points: list[tuple[float, float]] = field(default_factory=list)
    final: Pose2D | None = None


def truth_tracks(
    truths: Sequence[SimTruth], default_size: float = 0.025
) -> tuple[list[Pose2D], dict[str, BrickTrack]]:
    """The robot's poses and each brick's path, in tick order."""
    ordered = sorted(truths, key=lambda t: (t.tick, t.header.stamp))
    bricks: dict[str, BrickTrack] = {}
    for t in ordered:
        for b in t.bricks:
            track = bricks.setdefault(b.name, BrickTrack(b.name, b.color, default_size))
            track.points.append((b.pose.x, b.pose.y))
            track.final = b.pose
    return [t.robot for t in ordered], bricks


def trajectory_size_px(world: World, scale: float = TRAJECTORY_SCALE) -> tuple[int, int]:
    """(width, height) of the picture top_down draws for this world."""
    a = world.scenario.arena
    return round(a.width * scale) + 2 * MARGIN, round(a.depth * scale) + 2 * MARGIN


def trajectory_image(
    world: World, truths: Sequence[SimTruth], scale: float = TRAJECTORY_SCALE
) -> np.ndarray:
    """The arena at the end of the recording with the robot's path and each brick's path.

    The world is put into the last recorded state (robot pose, bricks at their final poses, arm and
    fingers) so sim/render draws it as it was. Brick paths and start markers are added with cv2
    underneath the final bricks and the robot body (their pixels are restored from the render);
    bricks the scenario does not know are drawn as plain squares.
    """
    ordered = sorted(truths, key=lambda t: (t.tick, t.header.stamp))
    robot_path, tracks = truth_tracks(ordered)
    if ordered:
        _pose_world(world, ordered[0], ordered[-1])
    rendered = top_down(
        world, scale=scale, trajectory=robot_path, rays=False, camera_view_area=False
    )
    image = rendered.copy()
    sizes = {b.name: b.size for b in world.bricks}
    at = _Pixels(scale, world.scenario.arena.depth)
    _draw_tracks(image, tracks, sizes, at)
    if robot_path:
        cv2.circle(image, at.px(robot_path[0].x, robot_path[0].y), 5, ROBOT_START, 2, cv2.LINE_AA)
    _restore_bodies(image, rendered, world, at)
    for track in tracks.values():
        if track.name not in sizes and track.final is not None:
            f = track.final
            cv2.fillPoly(
                image,
                [at.square(f.x, f.y, track.size, f.theta)],
                BGR.get(track.color, INK),
                cv2.LINE_AA,
            )
    cv2.putText(
        image,
        "paths: robot (purple, circle = start), bricks (dark, hollow square = start)",
        (MARGIN, MARGIN - 14),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.35,
        INK,
        1,
        cv2.LINE_AA,
    )
    return image


@dataclass(frozen=True)
class _Pixels:
    """Arena metres to the pixels of sim/render's top-down picture (y up in the arena, down in it)."""

    scale: float
    depth: float

    def px(self, x: float, y: float) -> tuple[int, int]:
        return round(MARGIN + x * self.scale), round(MARGIN + (self.depth - y) * self.scale)

    def square(self, x: float, y: float, size: float, theta: float) -> np.ndarray:
        return np.array(
            [self.px(cx, cy) for cx, cy in rectangle(x, y, size, size, theta)], dtype=np.int32
        )


def _draw_tracks(
    image: np.ndarray, tracks: dict[str, BrickTrack], sizes: dict[str, float], at: _Pixels
) -> None:
    """Each brick's path, darker than the brick, and a hollow square where it started."""
    for track in tracks.values():
        ink = shade(BGR.get(track.color, INK), 0.6)
        pts = np.array([at.px(x, y) for x, y in track.points], dtype=np.int32)
        if len(pts) > 1 and np.ptp(pts, axis=0).max() > 0:
            cv2.polylines(image, [pts], False, ink, 1, cv2.LINE_AA)
        start = track.points[0]
        cv2.polylines(
            image,
            [at.square(*start, sizes.get(track.name, track.size), 0.0)],
            True,
            ink,
            1,
            cv2.LINE_AA,
        )


def _restore_bodies(image: np.ndarray, rendered: np.ndarray, world: World, at: _Pixels) -> None:
    """The final bricks and the robot's body drawn over the paths again (their rendered pixels)."""
    on_top = np.zeros(image.shape[:2], dtype=np.uint8)
    for b in world.bricks:
        cv2.fillPoly(on_top, [at.square(*b.pose[:2], b.size, b.pose[2])], 255)
    body = world.robot.body.position
    cv2.circle(on_top, at.px(body.x, body.y), round(BODY_RADIUS * at.scale) + 1, 255, -1)
    image[on_top > 0] = rendered[on_top > 0]


def _pose_world(world: World, first: SimTruth, last: SimTruth) -> None:
    """Advance the clock to the last stamp (for the picture's caption), then place everything."""
    elapsed = (last.header.stamp - first.header.stamp) / 1e9
    if elapsed > 0 and math.isfinite(elapsed):
        # zero wheel speeds and one substep: nothing moves, only the clock runs (cheap for long runs)
        substep, world.substep = world.substep, elapsed
        world.step(Commands(), elapsed)
        world.substep = substep
    body = world.robot.body
    body.position = (last.robot.x, last.robot.y)
    body.angle = last.robot.theta
    body.velocity, body.angular_velocity = (0.0, 0.0), 0.0
    recorded = {b.name: b for b in last.bricks}
    for brick in world.bricks:
        if brick.name in recorded:
            pose = recorded[brick.name].pose
            brick.body.position = (pose.x, pose.y)
            brick.body.angle = pose.theta
    gripper = world.gripper_unit
    gripper.arm, gripper.opening = last.arm, last.opening
    if gripper.held is not None and last.grasped != gripper.held.name:
        gripper.release()  # e.g. task 1B starts holding a brick: do not draw it as still held
