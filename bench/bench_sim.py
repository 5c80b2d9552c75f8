"""Simulator speed: one robot, the control loop a sim node runs, 45 ms ticks.

Each tick: step the physics 45 ms (5 ms substeps), read IR, odometry and gripper, render the
camera, read the ground truth. Prints the speed as a multiple of real time and where the time
goes, plus the camera's frame rate on its own.

    python bench/bench_sim.py [--scenario task1a] [--seconds 60]
"""

from __future__ import annotations

import argparse
import math
import time

from nad.sim.world import Commands, World

TICK = 0.045


def _commands(t: float) -> Commands:
    """Wander: drive in arcs, turn on the spot, move the arm now and then."""
    phase = int(t // 3.0) % 4
    arm = 0.0 if int(t // 7.0) % 2 else 1.0
    if phase == 0:
        return Commands(0.10, 0.10, arm=arm)
    if phase == 1:
        return Commands(-0.06, 0.06, arm=arm)
    if phase == 2:
        return Commands(0.12, 0.07, arm=arm, gripper="close")
    return Commands(-0.08, -0.08, arm=arm, gripper="open")


def control_loop(scenario: str, seconds: float) -> dict[str, float]:
    world = World.from_scenario(scenario)
    cost = {"physics": 0.0, "ir": 0.0, "camera": 0.0, "other reads": 0.0}
    clock = time.perf_counter
    start = clock()
    for k in range(round(seconds / TICK)):
        t0 = clock()
        world.step(_commands(k * TICK), TICK)
        t1 = clock()
        world.proximity()
        t2 = clock()
        world.camera()
        t3 = clock()
        world.odometry()
        world.gripper()
        world.truth()
        t4 = clock()
        cost["physics"] += t1 - t0
        cost["ir"] += t2 - t1
        cost["camera"] += t3 - t2
        cost["other reads"] += t4 - t3
    cost["total"] = clock() - start
    return cost


def camera_fps(scenario: str, frames: int = 3000) -> float:
    world = World.from_scenario(scenario)
    p = world.robot.body.position
    bricks = world.visible_bricks()
    start = time.perf_counter()
    for i in range(frames):
        world.cam.render(p.x, p.y, 2 * math.pi * i / frames, bricks)
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="task1a")
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds")
    args = parser.parse_args()

    cost = control_loop(args.scenario, args.seconds)
    total = cost.pop("total")
    print(
        f"scenario {args.scenario}: {args.seconds:.0f} s simulated in {total:.3f} s wall, "
        f"{TICK * 1000:.0f} ms ticks, camera + IR read every tick"
    )
    print(f"speed: {args.seconds / total:.1f} x real time (target >= 50 x)")
    for part, seconds in cost.items():
        print(
            f"  {part:12s} {seconds / args.seconds * 1000:7.2f} ms per simulated s  "
            f"{seconds / total * 100:5.1f} %  ({seconds / (args.seconds / TICK) * 1e6:7.1f} us per tick)"
        )
    print(
        f"  {'loop/other':12s} {(total - sum(cost.values())) / args.seconds * 1000:7.2f} ms per simulated s"
    )
    print(f"physics alone: {args.seconds / cost['physics']:.0f} x real time")
    fps = camera_fps(args.scenario)
    print(f"camera alone, 360 deg sweep: {fps:.0f} frames/s at 160x120 (target >= 1000)")


if __name__ == "__main__":
    main()
