"""``nad sim ...`` subcommands: list the shipped scenarios, draw a scenario."""

from __future__ import annotations

import argparse
import sys

from sim.scenario import ScenarioError, available_scenarios, load_scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser("sim", help="the arena simulator: scenarios and pictures",
                                description="The arena simulator (physics, IR, gripper, camera).")
    sub = sim.add_subparsers(dest="sim_command", required=True, metavar="COMMAND")

    ls = sub.add_parser("list", help="list the shipped scenarios",
                        description="List the scenarios shipped in sim/scenarios/ with their descriptions.")
    ls.set_defaults(func=_list)

    render = sub.add_parser(
        "render", help="draw a scenario top-down (and the camera view) as PNG",
        description="Draw SCENARIO as a top-down PNG: floor, ground patches, obstacles, bricks, the "
                    "robot with its gripper, IR rays and the camera's field of view on the floor. "
                    "Optionally drive the robot first and overlay its trajectory.")
    render.add_argument("scenario", metavar="SCENARIO",
                        help="a shipped scenario name (e.g. task1a) or the path of a .toml file")
    render.add_argument("--out", required=True, help="PNG file for the top-down view")
    render.add_argument("--camera-out", help="PNG file for the robot's camera view (enlarged 4x)")
    render.add_argument("--drive", nargs=3, type=float, metavar=("LEFT", "RIGHT", "SECONDS"),
                        help="first drive with these wheel speeds (m/s) for SECONDS, drawing the trajectory")
    render.add_argument("--scale", type=float, default=600.0, help="pixels per metre (default 600)")
    render.set_defaults(func=_render)


def _list(args: argparse.Namespace) -> int:
    for name in available_scenarios():
        try:
            print(f"{name:10s} {load_scenario(name).description}")
        except ScenarioError as exc:
            print(f"{name:10s} BROKEN: {exc}")
    return 0


def _render(args: argparse.Namespace) -> int:
    # imported here so that `nad --help` does not pay for pymunk and cv2
    from sim.render import camera_view, save_png, top_down
    from sim.world import Commands, World

    if not 10 <= args.scale <= 5000:
        print("error: --scale must be between 10 and 5000 pixels per metre", file=sys.stderr)
        return 2
    try:
        world = World.from_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    trajectory = [world.robot_pose()]
    if args.drive:
        left, right, seconds = args.drive
        if not 0 <= seconds <= 600:
            print("error: --drive SECONDS must be between 0 and 600", file=sys.stderr)
            return 2
        dt = 0.045
        for _ in range(round(seconds / dt)):
            world.step(Commands(left, right), dt)
            trajectory.append(world.robot_pose())
    world.proximity()
    try:
        save_png(args.out, top_down(world, scale=args.scale, trajectory=trajectory))
        print(f"wrote {args.out}")
        if args.camera_out:
            save_png(args.camera_out, camera_view(world))
            print(f"wrote {args.camera_out}")
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0
