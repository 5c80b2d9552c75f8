"""Scenario generator (sim/generate.py, `nad sim generate`) and the scenario [task] table."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from nad.sim import generate as gen
from nad.sim import layers
from nad.sim.cli import register
from nad.sim.generate import Knobs, generate, generate_one
from nad.sim.layout import free_space, reachable, task_reachable
from nad.sim.scenario import ScenarioError, TaskSpec, load_scenario, parse_scenario
from nad.sim.world import World
from tests.helpers.commands import run_command
from tests.sim.sim_testkit import HUE, color_mask, write_bad


# ---- scenario format: [task], patch bounds, held bricks -------------------------------------
@pytest.mark.parametrize(
    "name, goal, target, ground",
    [
        ("task1a", "deliver", "green", "lightblue"),
        ("task1b", "deliver", "green", "lightblue"),
        ("task2a", "push", "blue", "lightyellow"),
        ("task2b", "deliver", "blue", "lightyellow"),
    ],
)
def test_shipped_tasks_name_their_goal(name, goal, target, ground):
    task = load_scenario(name).task
    assert task == TaskSpec(goal=goal, params={"object": target, "ground": ground})


def test_task_is_empty_when_absent_and_may_hold_params_only(tmp_path):
    assert load_scenario(write_bad(tmp_path, 'name = "x"\n')).task == TaskSpec(None, {})
    s = load_scenario(write_bad(tmp_path, '[task]\nparams = { object = "red" }\n'))
    assert s.task.goal is None and s.task.params == {"object": "red"}


@pytest.mark.parametrize(
    "text, words",
    [
        ("task = 3\n", ["[task]", "must be a table"]),
        ("[task]\nwhat = 1\n", ["[task]", "'what'", "unknown field", "allowed: goal, params"]),
        ("[task]\ngoal = 3\n", ["[task]", "'goal'", "non-empty string"]),
        ('[task]\ngoal = ""\n', ["[task]", "'goal'", "non-empty string"]),
        ("[task]\nparams = 3\n", ["[task]", "'params'", "table"]),
        ("[task]\nparams = { object = 1 }\n", ["[task]", "'params'", "'object'", "string"]),
    ],
)
def test_bad_task_tables_are_named(tmp_path, text, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write_bad(tmp_path, text))
    for word in ["bad.toml", *words]:
        assert word in str(info.value), str(info.value)


@pytest.mark.parametrize(
    "patch, field",
    [
        ({"color": "lightblue", "rect": [0.8, 0.8, 1.1, 0.9]}, "'rect'"),
        ({"color": "lightblue", "rect": [-0.1, 0.2, 0.2, 0.4]}, "'rect'"),
        ({"color": "lightgreen", "polygon": [[0.5, 0.5], [0.9, 0.5], [0.7, 1.2]]}, "'polygon'"),
    ],
)
def test_a_patch_reaching_outside_the_arena_is_refused(patch, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario({"patches": [patch]}, "p.toml")
    for word in ["p.toml", "[patches #1]", field, "outside the arena", "allowed"]:
        assert word in str(info.value), str(info.value)


def test_a_held_bricks_position_is_not_validated():
    for where in ({"x": 1.7, "y": -3.0}, {}, {"x": "left", "y": True}):
        s = parse_scenario(
            {"robot": {"holding": "red"}, "bricks": [{"name": "red", "color": "red", **where}]},
            "held.toml",
        )
        world = World(s)
        assert world.truth()[2] == "red"
        x, y, _ = world.brick("red").pose
        assert (x, y) == pytest.approx((0.56, 0.5))
    with pytest.raises(ScenarioError, match="'x'"):  # a brick on the floor still is checked
        parse_scenario({"bricks": [{"name": "red", "color": "red", "x": 1.7, "y": 0.5}]})


# ---- reachability on hand-made grids ---------------------------------------------------------
def _grid(rows: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """'.' free, '#' occupied, 'S' start (free)."""
    cells = np.array([list(r) for r in rows])
    return cells != "#", cells == "S"


def test_bfs_follows_a_winding_corridor():
    free, start = _grid(["S.#...", "#.#.#.", "#...#."])
    reach = reachable(free, start)
    assert reach[0, 5] and reach[2, 5] and reach[2, 3]
    assert reach.sum() == free.sum()


def test_bfs_does_not_cross_walls_or_corners():
    free, start = _grid(["S.#..", "..#..", "###.."])
    assert not reachable(free, start)[:, 3:].any()
    diag, s2 = _grid(["S#", "#."])
    assert reachable(diag, s2).sum() == 1  # 4-connected: no squeezing past a corner


def test_bfs_from_an_occupied_start_reaches_nothing():
    free, _ = _grid(["#..", "..."])
    start = np.zeros_like(free)
    start[0, 0] = True
    assert not reachable(free, start).any()


def _open_arena(**extra) -> dict:
    return {
        "robot": {"x": 0.2, "y": 0.2},
        "task": {"params": {"object": "red", "ground": "lightblue"}},
        "patches": [{"color": "lightblue", "rect": [0.7, 0.7, 0.95, 0.95]}],
        "bricks": [{"name": "red", "color": "red", "x": 0.5, "y": 0.5}],
        **extra,
    }


def test_free_space_keeps_the_robot_disc_off_walls_and_obstacles():
    post = {"shape": "cylinder", "x": 0.5, "y": 0.8, "radius": 0.05}
    s = parse_scenario(_open_arena(obstacles=[post]))
    free = free_space(s)
    assert free.shape == (100, 100)
    assert not free[0].any() and not free[:, 4].any() and free[:, 5].any()  # 0.05 m from the wall
    assert not free[50, 80] and not free[50, 89] and free[50, 91]  # 0.05 + 0.05 around the post
    assert not free[50, 50] and free_space(s, skip=("red",))[50, 50]  # a brick is in the way


def test_task_reachable_needs_paths_to_the_target_and_to_the_goal():
    assert task_reachable(parse_scenario(_open_arena()))
    # a wall of boxes across the arena between the robot and the target
    across = [
        {"shape": "box", "x": 0.35, "y": y, "length": 0.03, "width": 0.2}
        for y in (0.1, 0.3, 0.5, 0.7, 0.9)
    ]
    assert not task_reachable(parse_scenario(_open_arena(obstacles=across)))
    # the target reachable but the goal corner closed off
    corner = [
        {"shape": "box", "x": 0.65, "y": 0.85, "length": 0.03, "width": 0.3},
        {"shape": "box", "x": 0.85, "y": 0.65, "length": 0.3, "width": 0.03},
    ]
    assert not task_reachable(parse_scenario(_open_arena(obstacles=corner)))
    with pytest.raises(ValueError, match="params ground"):
        task_reachable(parse_scenario(_open_arena(task={"params": {"object": "red"}})))


# ---- the generator ---------------------------------------------------------------------------
def test_same_seed_same_bytes_other_seed_other_arenas():
    a, b = generate(7, 3), generate(7, 3)
    assert [g.text for g in a] == [g.text for g in b]
    assert [g.file_name for g in a] == ["gen-7-0000.toml", "gen-7-0001.toml", "gen-7-0002.toml"]
    assert generate_one(7, 2).text == a[2].text  # a file does not depend on the count
    assert len({g.text for g in a}) == 3
    assert all(x.text != y.text for x, y in zip(a, generate(8, 3), strict=True))
    knobbed = generate(7, 1, Knobs(placement="in-view"))[0]
    assert knobbed.text != a[0].text


def _nearest(world: World, x: float, y: float, mask: int, skip=()) -> float:
    """Distance from a point to the nearest shape of these categories (but skipped bodies)."""
    best = math.inf
    for hit in world.space.point_query((x, y), 2.0, pymunk.ShapeFilter(mask=mask)):
        if hit.shape.body not in skip:
            best = min(best, hit.distance)
    return best


def _check_valid(world: World, placement: str) -> None:
    s = world.scenario
    target = next(b for b in s.bricks if b.color == s.task.params["object"])
    assert s.task.goal is None and s.task.params["ground"] in {p.color for p in s.patches}
    assert sorted(p.color for p in s.patches) == ["lightblue", "lightgreen", "lightyellow"]
    assert [b.color for b in s.bricks].count(target.color) == 1
    assert s.camera.tilt == 0.45 and s.arena.width == s.arena.depth == 1.0 and s.description
    boxes = [(*p.polygon[0], *p.polygon[2]) for p in s.patches]
    for x0, y0, x1, y1 in boxes:
        assert 0 <= x0 < x1 <= 1 and 0 <= y0 < y1 <= 1
        for a0, b0, a1, b1 in boxes:
            if (a0, b0) != (x0, y0):
                assert not (x0 < a1 and a0 < x1 and y0 < b1 and b0 < y1)
    skip = {world.robot.body}
    if placement in ("at-gripper", "in-gripper"):
        skip.add(world.brick(target.name).body)
    pose = world.robot_pose()
    robot_clear = _nearest(world, pose.x, pose.y, layers.SCENERY | layers.BRICK, skip)
    assert robot_clear >= 0.035 + 0.02 - 1e-6
    _, bricks, _ = world.truth()
    for b in bricks:
        assert b.patch is None
        if b.grasped or (placement == "walled-in" and b.name == target.name):
            continue
        assert _nearest(world, b.pose.x, b.pose.y, layers.SCENERY) >= 0.08 - 1e-6
        for o in bricks:
            if o is not b:
                assert math.hypot(b.pose.x - o.pose.x, b.pose.y - o.pose.y) >= 0.08 - 1e-6
    assert task_reachable(s) == (placement != "walled-in")


def _holds(world: World, placement: str) -> None:
    s = world.scenario
    target = next(b for b in world.truth()[1] if b.color == s.task.params["object"])
    pixels = color_mask(world.camera()[0], HUE[target.color]).sum()
    if placement == "in-view":
        assert pixels >= 10
    elif placement == "out-of-view":
        assert pixels == 0
    elif placement == "behind-obstacle":
        r = world.robot_pose()
        hits = world.space.segment_query(
            (r.x, r.y),
            (target.pose.x, target.pose.y),
            0.0,
            pymunk.ShapeFilter(mask=layers.OBSTACLE),
        )
        assert hits
    elif placement == "at-gripper":
        assert world.gripper() == (1.0, 1.0, True) and world.truth()[2] is None
    elif placement == "in-gripper":
        arm, opening, present = world.gripper()
        assert world.truth()[2] == target.name and arm == 0.0 and opening == 0.5 and present
    elif placement == "walled-in":
        assert not task_reachable(s)


@pytest.mark.parametrize("placement", gen.PLACEMENTS)
def test_every_placement_gives_valid_files_with_its_property(tmp_path, placement):
    knobs = Knobs(placement=placement, obstacles=2)
    paths = gen.write_scenarios(tmp_path, 11, 3, knobs)
    assert [p.name for p in paths] == [f"gen-11-000{i}.toml" for i in range(3)]
    for path in paths:
        world = World.from_scenario(path)
        assert world.scenario.name == path.stem
        _check_valid(world, placement)
        _holds(world, placement)


def test_knobs_choose_colours_counts_and_the_arm():
    knobs = Knobs(target="blue", ground="lightgreen", distractors=5, obstacles=3)
    s = generate_one(3, 0, knobs).scenario
    assert s.task.params == {"object": "blue", "ground": "lightgreen"}
    assert [b.color for b in s.bricks] == ["blue", "red", "green", "red", "green", "red"]
    assert len({b.name for b in s.bricks}) == 6 and len(s.obstacles) == 3
    assert generate_one(3, 0, Knobs(arm="up")).scenario.robot.arm == 0.0
    default = generate_one(3, 0).scenario.robot
    assert default.arm == 1.0 and default.opening == 1.0
    arms = {g.scenario.robot.arm for g in generate(3, 8, Knobs(arm="random"))}
    assert arms == {0.0, 1.0}
    walled = generate_one(3, 0, Knobs(placement="walled-in", obstacles=0)).scenario
    assert len(walled.obstacles) == 4  # just the fence
    behind = generate_one(3, 0, Knobs(placement="behind-obstacle", obstacles=1)).scenario
    assert [o.name for o in behind.obstacles] == ["blocker"]


def test_twins_add_bricks_of_the_target_colour_and_leave_other_arenas_as_they_were():
    assert generate_one(5, 2, Knobs(twins=0)).text == generate_one(5, 2).text
    plain = generate_one(5, 2).scenario
    twins = generate_one(5, 2, Knobs(twins=2)).scenario
    target = plain.task.params["object"]
    assert [b.color for b in twins.bricks].count(target) == 3
    assert twins.bricks[: len(plain.bricks)] == plain.bricks  # drawn after everything else
    assert {b.name for b in twins.bricks} >= {f"{target}-twin-1", f"{target}-twin-2"}


@pytest.mark.parametrize(
    "knobs, option",
    [
        (Knobs(obstacles=11), "obstacles"),
        (Knobs(distractors=-1), "distractors"),
        (Knobs(target="purple"), "target"),
        (Knobs(placement="nowhere"), "placement"),
        (Knobs(arm="down", placement="in-gripper"), "arm"),
        (Knobs(arm="up", placement="at-gripper"), "arm"),
        (Knobs(placement="behind-obstacle", obstacles=0), "obstacles"),
        (Knobs(twins=4), "twins"),
    ],
)
def test_bad_knobs_name_the_option(knobs, option):
    with pytest.raises(gen.GenerateError) as info:
        generate_one(0, 0, knobs)
    assert info.value.option == option


def test_an_impossible_arena_fails_after_a_bounded_number_of_attempts(monkeypatch):
    monkeypatch.setattr(gen, "PATCH_SIDE", 0.6)  # three 0.6 m squares never fit apart
    monkeypatch.setattr(gen, "ARENA_TRIES", 3)
    monkeypatch.setattr(gen, "ITEM_TRIES", 10)
    with pytest.raises(gen.GenerateError, match="gen-0-0000: no valid arena in 3 attempts"):
        generate_one(0, 0)


# ---- the CLI ---------------------------------------------------------------------------------
def _run_cli(*argv: str) -> int:
    return run_command(register, ["sim", "generate", *argv])


def test_the_cli_offers_every_placement_of_the_generator(capsys):
    """The CLI offers every placement the generator knows (sim/placements.py, so that ``nad
    --help`` does not import the generator)."""
    with pytest.raises(SystemExit):
        _run_cli("--seed", "1", "--out", "x", "--placement", "nowhere")
    offered = capsys.readouterr().err.split("choose from ")[1].split(")")[0]
    assert offered.replace("'", "").split(", ") == list(gen.PLACEMENTS)


def test_cli_writes_count_files_and_reports_them(tmp_path, capsys):
    out = tmp_path / "new" / "dir"
    assert (
        _run_cli(
            "--seed",
            "5",
            "--count",
            "4",
            "--out",
            str(out),
            "--placement",
            "in-view",
            "--target",
            "red",
        )
        == 0
    )
    files = sorted(out.glob("*.toml"))
    assert [f.name for f in files] == [f"gen-5-000{i}.toml" for i in range(4)]
    assert all(load_scenario(f).task.params["object"] == "red" for f in files)
    printed = capsys.readouterr().out
    assert "[4/4]" in printed and "wrote 4 scenario(s)" in printed
    assert files[2].read_text() == generate_one(5, 2, Knobs(placement="in-view", target="red")).text


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--count", "0"], ["--count", "1..10000"]),
        (["--obstacles", "-1"], ["--obstacles", "0..10"]),
        (["--distractors", "many"], ["--distractors", "integer"]),
        (["--placement", "nowhere"], ["--placement", "invalid choice"]),
        (["--target", "purple"], ["--target", "invalid choice"]),
        (["--arm", "down", "--placement", "in-gripper"], ["--arm", "in-gripper"]),
        (["--placement", "behind-obstacle", "--obstacles", "0"], ["--obstacles", "blocking box"]),
    ],
)
def test_cli_refuses_bad_knobs_naming_the_option(tmp_path, capsys, argv, words):
    with pytest.raises(SystemExit) as info:
        _run_cli("--seed", "1", "--out", str(tmp_path / "o"), *argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, err
    assert not (tmp_path / "o").exists()


def test_a_larger_arena_is_drawn_inside_its_own_size_and_a_bad_size_is_named():
    from nad.sim.generate import GenerateError, Knobs, draw_scenario

    s = draw_scenario(24, 15, Knobs(obstacles=3, distractors=3, width=2.0, depth=1.5))
    assert (s.arena.width, s.arena.depth) == (2.0, 1.5)
    assert all(0 <= b.x <= 2.0 and 0 <= b.y <= 1.5 for b in s.bricks)
    assert any(b.x > 1.0 or b.y > 1.0 for b in (*s.bricks, s.robot))  # it uses the room
    with pytest.raises(GenerateError) as err:
        draw_scenario(1, 0, Knobs(width=0.3))
    assert err.value.option == "width"
