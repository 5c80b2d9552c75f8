"""Pictures and the `nad sim` commands."""

from __future__ import annotations

import cv2
import numpy as np

from nad.sim.cli import register
from nad.sim.colors import BGR
from nad.sim.render import camera_view, top_down, write_trajectory
from nad.sim.world import Commands
from tests.helpers.commands import command_parser
from tests.sim.sim_testkit import brick, make_world, run


def _parser():
    return command_parser(register)


def test_top_down_shows_bricks_where_they_are_and_the_trajectory():
    w = make_world(robot={"x": 0.3, "y": 0.3}, bricks=[brick(x=0.8, y=0.8, color="blue")])
    before = top_down(w, scale=200)
    assert before.shape == (200 + 48, 200 + 48, 3)
    px = (24 + round(0.8 * 200), 24 + round((1 - 0.8) * 200))
    assert tuple(int(c) for c in before[px[1], px[0]]) == BGR["blue"]
    poses = [w.robot_pose()]
    for _ in range(20):
        run(w, Commands(0.1, 0.08), 0.1)
        poses.append(w.robot_pose())
    w.proximity()
    after = top_down(w, scale=200, trajectory=poses)
    assert np.abs(after.astype(int) - before.astype(int)).sum(axis=2).astype(bool).sum() > 200


def test_camera_view_is_the_enlarged_frame():
    w = make_world()
    big = camera_view(w, zoom=3)
    assert big.shape == (360, 480, 3)
    assert np.array_equal(big[::3, ::3], w.camera()[0])


def test_cli_render_writes_pngs(tmp_path, capsys):
    out, cam = tmp_path / "arena.png", tmp_path / "sub" / "cam.png"
    args = _parser().parse_args(
        [
            "sim",
            "render",
            "task1a",
            "--out",
            str(out),
            "--camera-out",
            str(cam),
            "--drive",
            "0.1",
            "0.1",
            "0.5",
            "--scale",
            "300",
        ]
    )
    assert args.func(args) == 0
    arena, camera = cv2.imread(str(out)), cv2.imread(str(cam))
    assert arena.shape == (348, 348, 3)
    assert camera.shape == (480, 640, 3)
    assert "wrote" in capsys.readouterr().out


def test_cli_render_reports_a_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nwheels = 3\n")
    args = _parser().parse_args(["sim", "render", str(bad), "--out", str(tmp_path / "x.png")])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "wheels" in err
    assert not (tmp_path / "x.png").exists()


def test_cli_list_names_the_tasks(capsys):
    args = _parser().parse_args(["sim", "list"])
    assert args.func(args) == 0
    assert "task2b" in capsys.readouterr().out


def test_write_trajectory_saves_the_path_as_png(tmp_path):
    w = make_world(robot={"x": 0.3, "y": 0.3})
    poses = []
    for _ in range(30):
        run(w, Commands(0.1, 0.1), 0.1)
        p = w.robot_pose()
        poses.append((p.x, p.y, p.theta))
    path = write_trajectory(w, poses, tmp_path / "out" / "traj.png", scale=200)
    image = cv2.imread(str(path))
    assert image.shape == (248, 248, 3)
    # the path's colour is drawn between the start and the robot
    mid = (24 + round(0.45 * 200), 24 + round((1 - 0.3) * 200))
    assert tuple(int(c) for c in image[mid[1], mid[0]]) == (180, 60, 160)
