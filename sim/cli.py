"""``nad sim ...`` subcommands: list the shipped scenarios, draw one, generate random ones."""

from __future__ import annotations

import argparse
import sys

from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.runtime.subcommands import add_command
from nad.sim.colors import BRICK_COLORS, PATCH_COLORS
from nad.sim.placements import PLACEMENTS
from nad.sim.realism.spec import profile_choices
from nad.sim.scenario import ScenarioError, available_scenarios, load_scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser(
        "sim",
        help="the arena simulator: scenarios and pictures",
        description="The arena simulator (physics, IR, gripper, camera).",
    )
    sub = sim.add_subparsers(dest="sim_command", required=True, metavar="COMMAND")

    add_command(sub, "list", _list)
    render = add_command(sub, "render", _render)
    render.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="a shipped scenario name (e.g. task1a) or the path of a .toml file",
    )
    render.add_argument("--out", required=True, help="PNG file for the top-down view")
    render.add_argument("--camera-out", help="PNG file for the robot's camera view (enlarged 4x)")
    render.add_argument(
        "--drive",
        nargs=3,
        type=float,
        metavar=("LEFT", "RIGHT", "SECONDS"),
        help="first drive with these wheel speeds (m/s) for SECONDS, drawing the trajectory",
    )
    render.add_argument("--scale", type=float, default=600.0, help="pixels per metre (default 600)")
    render.add_argument(
        "--realism",
        metavar="PROFILE",
        help=f"show the camera view under this realism profile ({profile_choices()}, or a "
        "TOML file; default: the scenario's [realism]), drawn from the scenario's seed",
    )
    _register_generate(sub)


def _int_in(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be {lo}..{hi}, got {value}")
        return value

    return parse


def _register_generate(sub: argparse._SubParsersAction) -> None:
    # placements and colours come from modules of their own: `nad --help` does not import the
    # generator (numpy)
    gen = add_command(sub, "generate", _generate)
    gen.add_argument(
        "--seed", type=_int_in(0, 2**32 - 1), required=True, help="seed of the draw (0 .. 2^32-1)"
    )
    gen.add_argument(
        "--count", type=_int_in(1, 10000), default=10, help="number of files (default 10)"
    )
    gen.add_argument(
        "--out", required=True, metavar="DIR", help="directory to write into (created if missing)"
    )
    _add_contents_arguments(gen)
    _add_start_arguments(gen)
    _add_arena_arguments(gen)
    gen.set_defaults(parser=gen)


def _add_contents_arguments(gen: argparse.ArgumentParser) -> None:
    """What each generated arena holds: obstacles, bricks, target and goal ground."""
    gen.add_argument(
        "--obstacles",
        type=_int_in(0, 10),
        default=1,
        help="free-standing obstacles (posts or bars), 0..10; behind-obstacle uses "
        "one of them as the blocking box, walled-in adds its fence on top "
        "(default 1)",
    )
    gen.add_argument(
        "--distractors",
        type=_int_in(0, 10),
        default=2,
        help="bricks besides the target, 0..10, colours cycling through the other two (default 2)",
    )
    gen.add_argument(
        "--twins",
        type=_int_in(0, 3),
        default=0,
        help="more bricks of the target's colour, 0..3 (default 0): a goal on any "
        "brick of that colour is met by any of them",
    )
    gen.add_argument(
        "--target",
        choices=(*BRICK_COLORS, "random"),
        default="random",
        help="colour of the target brick (default random)",
    )
    gen.add_argument(
        "--ground",
        choices=(*PATCH_COLORS, "random"),
        default="random",
        help="colour of the goal ground patch (default random)",
    )


def _add_start_arguments(gen: argparse.ArgumentParser) -> None:
    """Where the target and the arm start."""
    gen.add_argument(
        "--placement",
        default="anywhere",
        choices=PLACEMENTS,
        help="where the target starts: anywhere; in-view (in the camera image, not "
        "hidden); out-of-view; behind-obstacle (a box on the straight line "
        "robot -> target); at-gripper (between the open fingers, arm down); "
        "in-gripper (held, arm up); walled-in (fenced in: unreachable); "
        "default anywhere",
    )
    gen.add_argument(
        "--arm",
        choices=("up", "down", "random"),
        default=None,
        help="arm at the start (default: down, up for in-gripper); the gripper is "
        "open unless it holds the target",
    )


def _add_arena_arguments(gen: argparse.ArgumentParser) -> None:
    """The arena's size and its realism."""
    gen.add_argument(
        "--width", type=float, default=1.0, help="arena floor along x, m (0.6 .. 5; default 1.0)"
    )
    gen.add_argument(
        "--depth", type=float, default=1.0, help="arena floor along y, m (0.6 .. 5; default 1.0)"
    )
    gen.add_argument(
        "--realism",
        metavar="PROFILE",
        help=f"also draw each arena's realism within this profile ({profile_choices()}, or a "
        "TOML file) from its seed and write it into its [realism] table",
    )


def _list(args: argparse.Namespace) -> int:
    """list the shipped scenarios

    List the scenarios shipped in sim/scenarios/ with their descriptions."""
    for name in available_scenarios():
        try:
            print(f"{name:10s} {load_scenario(name).description}")
        except ScenarioError as exc:
            print(f"{name:10s} BROKEN: {exc}")
    return 0


def _render(args: argparse.Namespace) -> int:
    """draw a scenario top-down (and the camera view) as PNG

    Draw SCENARIO as a top-down PNG: floor, ground patches, obstacles, bricks, the robot with its
    gripper, IR rays and the camera's field of view on the floor. Optionally drive the robot
    first and overlay its trajectory."""
    # imported here so that `nad --help` does not pay for pymunk and cv2
    from nad.sim.render import camera_view, save_png, top_down
    from nad.sim.world import Commands, World

    if not 10 <= args.scale <= 5000:
        print("error: --scale must be between 10 and 5000 pixels per metre", file=sys.stderr)
        return 2
    try:
        world = World.from_scenario(args.scenario, args.realism)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    trajectory = [world.robot_pose()]
    if args.drive:
        left, right, seconds = args.drive
        if not 0 <= seconds <= 600:
            print("error: --drive SECONDS must be between 0 and 600", file=sys.stderr)
            return 2
        dt = CONTROL_TICK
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


def _generate(args: argparse.Namespace) -> int:
    """write random, valid scenario files

    Write COUNT random scenarios gen-SEED-NNNN.toml into DIR: an arena (1 m x 1 m unless
    --width / --depth), three ground patches, a target brick, distractor bricks and obstacles,
    with clearances that keep the task doable (only walled-in is unreachable on purpose). Each
    file names its target and goal ground in [task] (no goal: pick deliver or push). The same
    seed and options give identical files."""
    from nad.sim.generate import GenerateError, Knobs, write_scenarios

    knobs = Knobs(
        obstacles=args.obstacles,
        distractors=args.distractors,
        twins=args.twins,
        target=args.target,
        ground=args.ground,
        placement=args.placement,
        arm=args.arm,
        width=args.width,
        depth=args.depth,
    )
    try:
        knobs.check()
    except GenerateError as exc:
        args.parser.error(f"argument --{exc.option}: {exc}")

    def progress(i, path, g) -> None:
        t = g.scenario.task.params
        print(
            f"[{i + 1}/{args.count}] {path}: {t['object']} brick -> {t['ground']} ground, "
            f"{args.placement}",
            flush=True,
        )

    realism = None
    if args.realism is not None:
        from nad.sim.realism.spec import RealismError, load_realism

        try:
            realism = load_realism(args.realism)
        except RealismError as exc:
            args.parser.error(f"argument --realism: {exc}")
    try:
        paths = write_scenarios(args.out, args.seed, args.count, knobs, progress, realism)
    except GenerateError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: cannot write into {args.out}: {exc}", file=sys.stderr)
        return 1
    print(
        f"wrote {len(paths)} scenario(s) to {args.out} (seed {args.seed}, placement "
        f"{args.placement}, {args.obstacles} obstacle(s), {args.distractors} distractor(s)"
        f"{f', {args.twins} twin(s) of the target' if args.twins else ''}"
        f"{f', realism {args.realism}' if args.realism else ''}); "
        f"load one with World.from_scenario(path) or `nad sim render PATH --out arena.png`"
    )
    return 0
