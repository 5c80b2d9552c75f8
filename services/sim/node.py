"""The simulator node: the robot's sensors out, its commands in, on the same keys as the bridge.

A scenario of several robots (``[[robots]]``) puts each robot's sensors, camera and truth on its
own keys ``nad/<name>/...`` and takes its commands from them; the clock is one for all.

Lockstep (default for closed-loop runs): the node is the clock. Each tick it publishes
``nad/clock`` and every sensor stamped with the tick's time, then waits until the wheel, arm
and gripper commands stamped with that tick have arrived (or reports a timeout and goes on
with the last commands), then advances the physics by one tick. ``--rate R`` instead runs at R
times real time with whatever commands are newest.
"""

from __future__ import annotations

import argparse
import logging
import time

from nad.bus_schemas import UNSTAMPED, Clock, GripperState, MoverTruth, Proximity, SimTruth
from nad.services.camera.core import camera_image
from nad.services.dataflow import inputs
from nad.services.runtime import Node
from nad.services.runtime.log import kv
from nad.services.runtime.tick_driver import COMMANDS_LATE, LockstepInputs
from nad.services.runtime.ticker import Tick
from nad.services.sim.serial import SerialLine
from nad.services.sim.settings import UNTIL_GOAL_SETTLE, SimSettings, add_arguments
from nad.sim.realism.spec import load_realism
from nad.sim.scenario import load_scenario
from nad.sim.world import Commands, World

__all__ = [
    "COMMANDS_LATE",
    "UNTIL_GOAL_SETTLE",
    "SimNode",
    "SimService",
    "add_arguments",
    "build",
    "checked",
]
COMMAND_INPUTS = inputs("sim")  # each robot's commands, as the dataflow declares them
log = logging.getLogger("sim")


def _on(robot: str | None) -> dict[str, str]:
    """The keyword that puts a key under another robot; none for a scenario's one robot (it
    is the node's own --robot)."""
    return {} if robot is None else {"robot": robot}


def _input(robot: str | None, suffix: str) -> str:
    """A robot's command as the lockstep inputs name it."""
    return suffix if robot is None else f"{robot}/{suffix}"


class SimNode:
    """Publishes every robot's sensors on its own keys (``nad/<name>/...`` for the robots of a
    ``[[robots]]`` scenario) and one clock; in lockstep a tick waits for every robot's commands."""

    def __init__(
        self, node: Node, world: World, settings: SimSettings, serial: SerialLine | None = None
    ):
        self.node, self.world, self.settings = node, world, settings
        self.serial = serial  # commands come from the emulated serial line, sensors go out on it
        self.robots = world.names  # (None,) for a [robot] scenario: the node's own robot
        self.dt = settings.tick
        self.tick = 0
        self.commands_of = {
            r: Commands(left=0.0, right=0.0, arm=None, gripper=None) for r in self.robots
        }
        self.timeouts = 0
        self.poses: dict[str | None, list[tuple[float, float, float]]] = {
            r: [] for r in self.robots
        }
        node.sim_time_ns = 0  # the node's log lines on the bus go on the sim clock
        p = node.publisher
        bus_sensors = () if serial else ("sensors/proximity", "sensors/odometry", "sensors/gripper")
        self.pub = {"clock": p("clock")}
        # lockstep: a frame is vision's input for its tick, never dropped (TypedPublisher)
        self.robot_pub = {
            r: {
                s: p(s, **_on(r), lossless=settings.lockstep)
                for s in (*bus_sensors, "camera/image", "sim/truth")
            }
            for r in self.robots
        }
        self.inputs = {
            _input(r, suffix): (suffix, r) for r in self.robots for suffix in COMMAND_INPUTS
        }
        self.commands_in: LockstepInputs | None = None
        if settings.lockstep:
            lags = {name: COMMAND_INPUTS[suffix] for name, (suffix, _) in self.inputs.items()}
            routes = None if self.robots == (None,) else self.inputs
            self.commands_in = LockstepInputs(node, lags, settings.lockstep_timeout, routes=routes)
        elif serial is None:
            for r in self.robots:
                for suffix in COMMAND_INPUTS:
                    node.subscribe(suffix, self._on_command(r, suffix), **_on(r))
        self.last_wheels = dict.fromkeys(
            self.robots, time.monotonic()
        )  # newest wheel command (deadman)
        self.deadman_stops = 0
        # --until-goal: per robot, the tick to end at once its goal settled; the run ends at the last
        self.goal_end: dict[str | None, int | None] = dict.fromkeys(self.robots)
        if settings.until_goal:
            for r in self.robots:
                node.subscribe("org/goal/status", self._on_goal(r), **_on(r))

    @property
    def commands(self) -> Commands:
        """The first robot's commands (the one robot of a [robot] scenario)."""
        return self.commands_of[self.robots[0]]

    @property
    def end_tick(self) -> int | None:
        """--until-goal: the tick to end at, once every robot's goal settled."""
        ends = list(self.goal_end.values())
        settled = [e for e in ends if e is not None]
        return max(settled) if len(settled) == len(ends) else None

    def _on_goal(self, robot: str | None):
        def handle(msg, _key) -> None:
            """A goal reached, failed or cancelled ends the simulation ``settle`` ticks later; a
            new goal before then keeps it going."""
            if msg.state in ("reached", "failed", "cancelled"):
                self.goal_end[robot] = self.tick + UNTIL_GOAL_SETTLE
            elif msg.state == "active":
                self.goal_end[robot] = None

        return handle

    # ---- commands ---------------------------------------------------------------------------
    def _on_command(self, robot: str | None, suffix: str):
        def handle(msg, _key):
            self._apply(suffix, robot, msg)

        return handle

    def _apply(self, suffix: str, robot: str | None, msg) -> None:
        c = self.commands_of[robot]
        if suffix == "cmd/wheels":
            self.last_wheels[robot] = time.monotonic()
            c = Commands(left=msg.left, right=msg.right, arm=c.arm, gripper=c.gripper)
        elif suffix == "cmd/arm":
            c = Commands(left=c.left, right=c.right, arm=msg.position, gripper=c.gripper)
        elif msg.action != "hold":
            c = Commands(left=c.left, right=c.right, arm=c.arm, gripper=msg.action)
        self.commands_of[robot] = c

    # ---- one tick ---------------------------------------------------------------------------
    def stamp(self) -> int:
        return round(self.tick * self.dt * 1e9)

    def publish(self, real_time: bool = False) -> None:
        """The tick's clock and every robot's sensors, camera and truth.

        By default the clock first, then each robot's sensors, camera and truth: the order of
        lockstep (the golden recordings') and of the in-process system, which calls this itself
        and fires the services in the dataflow's order. ``real_time`` (the simulator's own loop
        off lockstep) puts the clock last, after what the robots' messages started has been
        dispatched: in a composed process (the world composition) the frame then goes vision
        -> motion -> wheels in memory before the organization's tick (in sim time it fires on
        the clock; when the clock came first it took ~0.3 ms of the frame's path), which then
        reads this frame's detections, as its lockstep input (lag 0) does. Within a robot's
        messages the frame then comes last, its truth before it, and the robot's members'
        warm-ups (``--low-latency``: services/runtime/composite.py) just before its render."""
        stamp = self.stamp()
        self.node.sim_time_ns = stamp
        clock = Clock(header=UNSTAMPED, tick=self.tick, dt=self.dt)
        if not real_time:
            self.pub["clock"].publish(clock, stamp)
        for r in self.robots:
            self._publish_robot(r, stamp, real_time)
            if real_time:  # this robot's frame through its services before the next render
                self.node.poll(0.0)
        if real_time:
            self.pub["clock"].publish(clock, stamp)

    def _publish_robot(self, r: str | None, stamp: int, real_time: bool = False) -> None:
        w, pub = self.world, self.robot_pub[r]
        arm, opening, present = w.gripper(r)
        if self.serial is None:
            values, angles = w.proximity(r)  # the message's own lists (proximity copies)
            pub["sensors/proximity"].publish(
                Proximity(header=UNSTAMPED, values=values, angles=angles), stamp
            )
            pub["sensors/odometry"].publish(w.odometry(r), stamp)
            pub["sensors/gripper"].publish(
                GripperState(header=UNSTAMPED, arm=arm, opening=opening, object_present=present),
                stamp,
            )
        if not real_time:
            self._publish_camera(r, stamp)
            self._publish_truth(r, stamp, arm, opening)
            return
        self._publish_truth(r, stamp, arm, opening)
        self._publish_camera(r, stamp, warm_up=True)

    def _publish_camera(self, r: str | None, stamp: int, warm_up: bool = False) -> None:
        """The robot's frame when one is due; ``warm_up``: its composed members' warm-ups
        (services/runtime/composite.py) just before the render."""
        if self.tick % self.settings.camera_every:
            return
        if warm_up and self.node.composite is not None:
            self.node.composite.warm_up(r or self.node.robot)
        # late or dropped frames under a realism profile; the world's own image (read-only
        # over bytes, which the message then holds without a copy)
        frame = self.world.camera_frame(r, copy=False)
        self.robot_pub[r]["camera/image"].publish(
            camera_image(frame.image, stamp, frame.model, taken_ns=frame.taken_ns), stamp
        )

    def _publish_truth(self, r: str | None, stamp: int, arm: float, opening: float) -> None:
        w = self.world
        robot, bricks, grasped = w.truth(r)
        self.poses[r].append((robot.x, robot.y, robot.theta))
        self.robot_pub[r]["sim/truth"].publish(
            SimTruth(
                header=UNSTAMPED,
                tick=self.tick,
                robot=robot,
                bricks=bricks,  # truth's own list
                arm=arm,
                opening=opening,
                grasped=grasped,
                contacts=w.contacts(r),
                movers=[MoverTruth(name=n, x=x, y=y) for n, (x, y) in w.movers.poses().items()],
            ),
            stamp,
        )

    def wait_commands(self, commands_in: LockstepInputs) -> None:
        """Lockstep: dispatch until this tick's commands are in, or the wait times out."""
        arrived = commands_in.wait(self.node, Tick(self.tick, self.stamp(), self.dt))
        if arrived is None:
            return  # stopping
        tick, msgs = arrived
        for name, msg in msgs.items():
            self._apply(*self.inputs[name], msg)
        if tick.missing:
            self.timeouts += 1
            log.warning(
                COMMANDS_LATE,
                extra=kv(tick=tick.index, missing=",".join(tick.missing), timeouts=self.timeouts),
            )

    def _wait_period(self, next_due: float) -> None:
        """Real time: dispatch commands until the next tick is due."""
        while not self.node.stopping:
            remaining = next_due - time.monotonic()
            if remaining <= 0:
                return
            self.node.poll(min(remaining, 0.05))

    def _deadman(self) -> None:
        """Real time on the bus: wheel commands that stop for ``--deadman`` s (motion gone, the
        router restarting) stop the wheels, as the bridge does on a real robot."""
        for r, c in self.commands_of.items():
            if (c.left or c.right) and time.monotonic() - self.last_wheels[
                r
            ] > self.settings.deadman:
                self.commands_of[r] = Commands(left=0.0, right=0.0, arm=c.arm, gripper=c.gripper)
                self.deadman_stops += 1
                log.warning(
                    "no wheel command for the deadman time: wheels stopped",
                    extra=kv(
                        tick=self.tick,
                        deadman_s=self.settings.deadman,
                        stops=self.deadman_stops,
                        **_on(r),
                    ),
                )

    def run(self) -> None:
        s = self.settings
        max_ticks = None if s.duration is None else round(s.duration / self.dt)
        next_due = time.monotonic()
        while (
            not self.node.stopping
            and (max_ticks is None or self.tick < max_ticks)
            and (self.end_tick is None or self.tick < self.end_tick)
        ):
            started, waited = time.perf_counter(), 0.0
            self.publish(real_time=self.commands_in is None)
            if self.commands_in is not None:
                waited = time.perf_counter()
                self.wait_commands(self.commands_in)
                waited = time.perf_counter() - waited
            else:
                next_due += self.dt / s.rate
                self._wait_period(next_due)
            if self.serial is not None:
                self.commands_of[None] = self.serial.commands()
            elif self.commands_in is None:
                self._deadman()
            self.world.step(self.commands_of, self.dt)
            if self.serial is not None:
                self.serial.after_step(self.world)
            self.tick += 1
            if self.commands_in is not None:  # lockstep: the split bench/bench_lockstep.py prints
                self.node.tick_time.add(time.perf_counter() - started - waited, waited)
        log.info(
            "simulation ended",
            extra=kv(
                ticks=self.tick, sim_time=f"{self.tick * self.dt:.2f}s", timeouts=self.timeouts
            ),
        )


class SimService:
    """The simulator as a service with its own loop: wait for the others, then tick (see
    services.runtime.service.run_service)."""

    def __init__(self, node: Node, settings: SimSettings):
        self.node, self.settings = node, settings
        self.world = World.from_scenario(settings.scenario, settings.realism)
        link = settings.serial_link
        self.serial = (
            SerialLine(self.world, str(link) if link else None) if settings.serial_pty else None
        )
        self.sim = SimNode(node, self.world, settings, self.serial)

    def run(self) -> None:
        s, node = self.settings, self.node
        if self.serial is not None:
            print(f"serial pty: {self.serial.open()}", flush=True)
        node.announce()
        if s.wait_for:
            missing = _wait_for(node, s.wait_for, s.wait_timeout)
            if missing:
                log.warning(
                    f"starting without {', '.join(sorted(missing))} (not live after {s.wait_timeout} s)"
                )
            # No settle sleep: a service declares its subscriptions before its token, and the
            # router passes both to us in that order, so a live service hears the first tick.
        self.sim.run()

    def close(self) -> None:
        if self.serial is not None:
            self.serial.close()
        if self.settings.trajectory is not None:
            from nad.sim.render import write_trajectory

            write_trajectory(self.world, self.sim.poses, self.settings.trajectory)


def _wait_for(node: Node, wanted: tuple[str, ...], timeout_s: float) -> set[str]:
    """Wait for services, ``robot/service`` for another robot's; the ones still missing."""
    by_robot: dict[str | None, list[str]] = {}
    for item in wanted:
        robot, _, service = item.rpartition("/")
        by_robot.setdefault(robot or None, []).append(service)
    deadline = time.monotonic() + timeout_s
    missing: set[str] = set()
    for owner, services in by_robot.items():
        left = node.wait_for(services, max(0.0, deadline - time.monotonic()), robot=owner)
        missing |= {s if owner is None else f"{owner}/{s}" for s in left}
    return missing


def checked(args: argparse.Namespace) -> SimSettings:
    """The settings, and the scenario read once, before the bus is opened: a bad one is named."""
    settings = SimSettings.from_args(args)
    scenario = load_scenario(settings.scenario)
    if settings.realism is not None:
        load_realism(settings.realism)  # a bad profile is named before the bus opens
    if settings.serial_pty and len(scenario.robot_specs) > 1:
        raise ValueError("--serial-pty emulates one robot; the scenario has several ([[robots]])")
    return settings


def build(node: Node, settings: SimSettings) -> SimService:
    return SimService(node, settings)
