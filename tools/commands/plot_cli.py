"""``nad plot FILE --out DIR``: paper-style figures of a recording.

Writes motivation.png and activation.png (time courses of every neuron, like Figs. 6-13),
motor_sequence.png (Gantt chart of the motor neurons), trajectory.png (top-down arena with the
robot's and the bricks' paths), scene_memory.png (motion's scene memory as a map, at the end of
the run or at --memory-at S), coupling_matrix.png (Fig. 3 of the network that ran) and
selection_fields.png (vision's selection fields: activation over visual angle x time, one panel
per brick colour; only for recordings that hold vision/fields).
A figure whose data the recording lacks is skipped with a warning; the others are still drawn.
"""

from __future__ import annotations

import argparse
import struct
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import nad.bus_schemas as bus
from nad.services.organization import DEFAULT_NETWORK
from nad.services.recorder.errors import RecordingError
from nad.services.recorder.reader import info, open_recording
from nad.services.recorder.run_metadata import RUN_METADATA, file_sha256
from nad.services.runtime.subcommands import add_documented, summary
from nad.sim.scenario import ScenarioError, available_scenarios

if TYPE_CHECKING:
    from nad.services.organization.network import Network

NETWORK_DIR = DEFAULT_NETWORK.parent
WANTED: dict[str, type[bus.Message]] = {
    "org/state": bus.OrgState,
    "org/behaviors": bus.Behaviors,
    "org/goal/status": bus.GoalStatus,
    "sim/truth": bus.SimTruth,
    "motion/memory": bus.SceneMemoryState,
    "vision/fields": bus.NeuralFields,
}


class PlotError(Exception):
    """A problem that stops ``nad plot`` before any figure is drawn."""


@dataclass
class Recorded:
    """What the figures need from one robot's messages."""

    robot: str
    metadata: dict[str, str]
    t0_ns: int
    end_ns: int
    messages: dict[str, list] = field(default_factory=dict)
    malformed: int = 0

    def of(self, suffix: str) -> list:
        return self.messages.get(suffix, [])


def read_recording(path: str | Path, robot: str | None = None) -> Recorded:
    """Decode the org/state, org/behaviors, org/goal/status and sim/truth messages of one robot."""
    try:
        summary = info(path)
    except RecordingError as err:
        raise PlotError(str(err)) from None
    except struct.error:  # the mcap reader fails this way on files shorter than its magic
        raise PlotError(
            f"{path}: not an MCAP recording (a file shorter than the MCAP magic bytes)"
        ) from None
    robots = sorted({r for c in summary.channels if (r := bus.robot_of_key(c.key))})
    if robot is None:
        if len(robots) > 1:
            raise PlotError(f"{path}: holds robots {', '.join(robots)}; choose one with --robot")
        robot = robots[0] if robots else bus.DEFAULT_ROBOT
    elif robots and robot not in robots:
        raise PlotError(
            f"{path}: no messages of robot {robot!r}; robots in it: {', '.join(robots)}"
        )
    rec = Recorded(robot, summary.metadata.get(RUN_METADATA, {}), 0, 0)
    stamps = []
    try:
        for m in open_recording(path, order="log_time"):
            t = bus.topic_for_key(m.key)
            if t is None or t.suffix not in WANTED or bus.robot_of_key(m.key) != robot:
                continue
            try:
                msg: Any = bus.decode(
                    WANTED[t.suffix], m.payload, m.key
                )  # WANTED's type for the suffix
            except bus.MalformedMessage:
                rec.malformed += 1
                continue
            rec.messages.setdefault(t.suffix, []).append(msg)
            stamps.append(msg.header.stamp)
    except RecordingError as err:
        raise PlotError(str(err)) from None
    rec.t0_ns, rec.end_ns = (min(stamps), max(stamps)) if stamps else (0, 0)
    return rec


def resolve_network(rec: Recorded, explicit: Network | None) -> tuple[Network, str, bool]:
    """The network that ran (by sha256 from the metadata or OrgState), else --network or the default.

    Returns the network, a line saying how it was chosen, and whether that line is a warning.
    """
    from nad.services.organization.network import load_network

    wanted = rec.metadata.get("network_sha256") or next(
        (s.network for s in rec.of("org/state") if s.network), ""
    )
    if explicit is not None and (not wanted or explicit.sha256 == wanted):
        return explicit, f"network {explicit.path} (from --network)", False
    if wanted:
        candidates = [Path(p) for p in (rec.metadata.get("network_file", ""),) if p]
        candidates += sorted(NETWORK_DIR.glob("*.toml"))
        for candidate in candidates:
            if candidate.is_file() and file_sha256(candidate) == wanted:
                note = f"; --network {explicit.path} is another file" if explicit else ""
                return (
                    load_network(candidate),
                    f"network {candidate} (sha256 {wanted[:12]} as recorded{note})",
                    bool(explicit),
                )
    fallback = explicit or load_network(DEFAULT_NETWORK)
    why = (
        f"recorded network sha256 {wanted[:12]} not found"
        if wanted
        else "the recording names no network"
    )
    return fallback, f"{why}; drawing {fallback.path} (sha256 {fallback.sha256[:12]})", True


def _stderr(text: str) -> None:
    print(text, file=sys.stderr)


class _Figures:
    """What plot_recording writes and warns about, reported as it goes."""

    def __init__(self, out: Path, say: Callable[[str], None], warn_to: Callable[[str], None]):
        self.out, self.say, self.warn_to = out, say, warn_to
        self.written: list[Path] = []
        self.warnings: list[str] = []

    def warn(self, text: str) -> None:
        self.warnings.append(text)
        self.warn_to(f"warning: {text}")

    def wrote(self, files: list[Path]) -> None:
        self.written.extend(files)
        for f in files:
            self.say(f"wrote {f}")


def plot_recording(
    path: str | Path,
    out_dir: str | Path,
    *,
    network: Network | None = None,
    scenario: str | None = None,
    robot: str | None = None,
    memory_at: float | None = None,
    say: Callable[[str], None] = print,
    warn_to: Callable[[str], None] = _stderr,
) -> tuple[list[Path], list[str]]:
    """Write every figure the recording has data for; returns (files written, warnings).

    Raises PlotError when the file cannot be read as a recording.
    """
    # here, not at the top: matplotlib, scipy and the renderer cost every `nad` command ~0.7 s
    from nad.tools.commands import recording_plots as rp

    rec = read_recording(path, robot)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = _Figures(out, say, warn_to)
    if rec.malformed:
        figs.warn(f"{rec.malformed} malformed message(s) skipped")
    scenario = scenario or rec.metadata.get("scenario", "")
    task = rp.task_label(scenario, Path(path).stem)
    _time_courses(rec, task, figs)
    _motor_sequence(rec, task, figs)
    _trajectory(rec, scenario, figs)
    _coupling_matrix(rec, network, figs)
    _scene_memory(rec, task, memory_at, figs)
    _selection_fields(rec, task, figs)
    return figs.written, figs.warnings


def _time_courses(rec: Recorded, task: str, figs: _Figures) -> None:
    from nad.tools.commands import recording_plots as rp

    history = rp.neuron_history(rec.of("org/state"))
    if history is None:
        figs.warn(f"no nad/{rec.robot}/org/state messages: time courses skipped")
        return
    if history.skipped:
        figs.warn(f"{history.skipped} org/state message(s) with another neuron count left out")
    figs.wrote(rp.time_course_figures(history, task, figs.out))


def _motor_sequence(rec: Recorded, task: str, figs: _Figures) -> None:
    from nad.tools.commands import recording_plots as rp

    behaviors = rec.of("org/behaviors")
    if not behaviors:
        figs.warn(f"no nad/{rec.robot}/org/behaviors messages: motor sequence skipped")
        return
    goal = rec.metadata.get("goal", "")
    rows = rp.on_periods(behaviors, rec.t0_ns)
    events = rp.goal_events(rec.of("org/goal/status"), rec.t0_ns)
    title = f"Motor sequence in task {task}" + (f" ({goal})" if goal else "")
    figs.wrote(
        [
            rp.gantt_figure(
                rows,
                events,
                figs.out / "motor_sequence.png",
                title,
                duration=(rec.end_ns - rec.t0_ns) / 1e9,
            )
        ]
    )


def _trajectory(rec: Recorded, scenario: str, figs: _Figures) -> None:
    from nad.sim.render import save_png
    from nad.sim.world import World
    from nad.tools.commands import recording_plots as rp

    truths = rec.of("sim/truth")
    if not truths:
        figs.warn(f"no nad/{rec.robot}/sim/truth messages: trajectory skipped")
    elif not scenario:
        figs.warn("the recording names no scenario: trajectory skipped (give --scenario NAME)")
    else:
        try:
            world = World.from_scenario(scenario)
        except ScenarioError as err:
            figs.warn(f"unknown or invalid scenario, trajectory skipped: {err}")
        else:
            figs.wrote([save_png(figs.out / "trajectory.png", rp.trajectory_image(world, truths))])


def _coupling_matrix(rec: Recorded, network: Network | None, figs: _Figures) -> None:
    from nad.services.organization.network import NetworkError
    from nad.services.organization.plots import matrix_figure

    try:
        net, how, is_warning = resolve_network(rec, network)
    except NetworkError as err:
        figs.warn(f"coupling matrix skipped: {err}")
    else:
        (figs.warn if is_warning else figs.say)(how)
        figs.wrote([matrix_figure(net, figs.out / "coupling_matrix.png")])


def _scene_memory(rec: Recorded, task: str, at: float | None, figs: _Figures) -> None:
    from nad.tools.commands import recording_plots as rp

    shown = rp.memory_at(rec.of("motion/memory"), rec.t0_ns, at)
    if shown is None:
        # not a warning: a recording made before the scene memory existed has none
        figs.say(f"no nad/{rec.robot}/motion/memory messages: scene memory skipped")
        return
    t = (shown.header.stamp - rec.t0_ns) / 1e9
    figs.wrote(
        [rp.memory_figure(shown, figs.out / "scene_memory.png", f"Scene memory in task {task}", t)]
    )


def _selection_fields(rec: Recorded, task: str, figs: _Figures) -> None:
    from nad.tools.commands import recording_plots as rp

    fields = rec.of("vision/fields")
    if not fields:  # recordings from before the fields (or with them off): nothing missing
        figs.say(f"no nad/{rec.robot}/vision/fields messages: selection_fields.png not drawn")
        return
    figs.wrote(
        [
            rp.selection_fields_figure(
                fields,
                figs.out / "selection_fields.png",
                f"Selection fields in task {task}",
                rec.t0_ns,
            )
        ]
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_documented(subparsers, "plot", summary(__doc__), __doc__)
    p.add_argument(
        "file",
        metavar="FILE",
        help="recording: .mcap file, first file of a split set, or directory",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="directory for the PNGs (default: <FILE stem>_plots in the current directory)",
    )
    p.add_argument(
        "--network",
        metavar="FILE",
        default=None,
        help="network TOML for the coupling matrix when the recorded one (by sha256) is not "
        f"found (default: {DEFAULT_NETWORK.name})",
    )
    p.add_argument(
        "--scenario",
        metavar="NAME",
        default=None,
        help="scenario for the trajectory instead of the recorded one; shipped: "
        + ", ".join(available_scenarios()),
    )
    p.add_argument(
        "--robot",
        metavar="NAME",
        default=None,
        help="robot whose messages to plot (default: the only one in the recording)",
    )
    p.add_argument(
        "--memory-at",
        metavar="S",
        type=float,
        default=None,
        help="time (s from the start) of the scene memory map (default: the end of the run)",
    )
    p.set_defaults(func=handle_plot)


def handle_plot(args: argparse.Namespace) -> int:
    """0: done (figures without data are skipped with a warning); 2: unreadable input."""
    from nad.services.organization.network import NetworkError, load_network

    out = args.out or f"{Path(args.file).stem}_plots"
    try:
        network = load_network(args.network) if args.network else None
        plot_recording(
            args.file,
            out,
            network=network,
            scenario=args.scenario,
            robot=args.robot,
            memory_at=args.memory_at,
        )
    except (PlotError, NetworkError) as err:
        print(f"nad plot: error: {err}", file=sys.stderr)
        return 2
    return 0
