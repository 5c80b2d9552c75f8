"""`nad plot` on the golden task-1A recording: every PNG, with the size its figure parameters give."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.services.organization.network import load_network
from nad.sim.colors import BGR
from nad.sim.render import MARGIN
from nad.sim.world import World
from nad.tools.commands import recording_plots as rp
from nad.tools.commands.plot_cli import (
    DEFAULT_NETWORK,
    read_recording,
    resolve_network,
)
from tests.plots.plot_helpers import (
    GOLDEN,
    derived_recording,
    golden_messages,
    plot_parser,
    png_size,
)

# figsize (inches) and dpi that services/organization/plots.py draws with
TIME_COURSE_FIGSIZE, MATRIX_FIGSIZE, ORG_PLOTS_DPI = (10, 7), (9, 9), 90


def test_all_figures_are_written_as_pngs_of_the_expected_size(plotted):
    out, written, warnings, _ = plotted
    assert warnings == []
    names = [
        "motivation.png",
        "activation.png",
        "motor_sequence.png",
        "trajectory.png",
        "coupling_matrix.png",
        "scene_memory.png",
        "selection_fields.png",
    ]
    assert sorted(p.name for p in written) == sorted(names)
    n_rows = len(rp.on_periods(golden_messages("org/behaviors")))
    gantt_w, gantt_h = rp.gantt_figsize(n_rows)
    expected = {
        "motivation.png": (
            TIME_COURSE_FIGSIZE[0] * ORG_PLOTS_DPI,
            TIME_COURSE_FIGSIZE[1] * ORG_PLOTS_DPI,
        ),
        "activation.png": (
            TIME_COURSE_FIGSIZE[0] * ORG_PLOTS_DPI,
            TIME_COURSE_FIGSIZE[1] * ORG_PLOTS_DPI,
        ),
        "motor_sequence.png": (round(gantt_w * rp.DPI), round(gantt_h * rp.DPI)),
        "trajectory.png": rp.trajectory_size_px(World.from_scenario("task1a")),
        "coupling_matrix.png": (
            MATRIX_FIGSIZE[0] * ORG_PLOTS_DPI,
            MATRIX_FIGSIZE[1] * ORG_PLOTS_DPI,
        ),
    }
    for name, size in expected.items():
        path = out / name
        assert png_size(path) == size, name
        image = cv2.imread(str(path))
        assert image is not None and image.shape[1::-1] == size, name
        assert image.std() > 10, f"{name} is blank"


def test_info_lines_name_every_file_written(plotted):
    _, written, _, said = plotted
    for path in written:
        assert f"wrote {path}" in said
    assert any("sha256" in line and "as recorded" in line for line in said)


def test_trajectory_shows_bricks_at_their_final_recorded_positions():
    truths = golden_messages("sim/truth")
    world = World.from_scenario("task1a")
    image = rp.trajectory_image(world, truths)
    depth, scale = world.scenario.arena.depth, rp.TRAJECTORY_SCALE

    def pixel(x, y):
        col, row = round(MARGIN + x * scale), round(MARGIN + (depth - y) * scale)
        return tuple(int(c) for c in image[row, col])

    first = {b.name: b.pose for b in truths[0].bricks}
    moved = 0
    for brick in truths[-1].bricks:
        assert pixel(brick.pose.x, brick.pose.y) == BGR[brick.color], brick.name
        start = first[brick.name]
        if np.hypot(brick.pose.x - start.x, brick.pose.y - start.y) > 0.05:
            moved += 1
            assert pixel(start.x, start.y) != BGR[brick.color], (
                f"{brick.name} still drawn at its start"
            )
    assert moved >= 1, "the golden run moves the target brick"


def test_the_recorded_network_is_found_by_its_sha256():
    rec = read_recording(GOLDEN)
    recorded_sha = next(s.network for s in rec.of("org/state") if s.network)
    net, how, is_warning = resolve_network(rec, None)
    assert net.sha256 == recorded_sha and not is_warning
    assert "as recorded" in how


def test_an_unknown_sha256_falls_back_to_the_default_network_with_a_warning():
    rec = read_recording(GOLDEN)
    rec.metadata = {**rec.metadata, "network_sha256": "0" * 64}
    net, how, is_warning = resolve_network(rec, None)
    assert is_warning and "not found" in how
    assert net.sha256 == load_network(DEFAULT_NETWORK).sha256


def test_the_cli_writes_the_figures_and_reports_them(tmp_path, capsys):
    # the golden run's behaviours and truth alone (its every figure is the fixture's): the
    # command's figures of them, and the skipped ones said on stderr
    recording = derived_recording(
        tmp_path / "run.mcap", lambda m: m.key.endswith(("org/behaviors", "sim/truth"))
    )
    args = plot_parser().parse_args(["plot", str(recording), "--out", str(tmp_path / "figs")])
    assert args.func(args) == 0
    stdout, stderr = capsys.readouterr()
    for name in ("motor_sequence", "trajectory", "coupling_matrix"):
        path = tmp_path / "figs" / f"{name}.png"
        assert path.is_file() and f"wrote {path}" in stdout
    assert "time courses skipped" in stderr and not (tmp_path / "figs" / "motivation.png").exists()


def test_a_brick_the_scenario_starts_holding_is_let_go_when_the_recording_ends_empty_handed():
    truths = golden_messages("sim/truth")
    assert truths[-1].grasped is None
    world = World.from_scenario("task1b")  # starts with the red brick in the gripper
    assert world.gripper_unit.held is not None
    rp.trajectory_image(world, truths)
    assert world.gripper_unit.held is None
    assert world.time == pytest.approx((truths[-1].header.stamp - truths[0].header.stamp) / 1e9)
