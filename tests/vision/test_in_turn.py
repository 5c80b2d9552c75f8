"""Calibration by showing each brick and patch in turn (in_turn.py, ``nad vision show``).

The showing is filmed by the simulator's camera under one draw of a realism profile
(tools/evaluation/showing.py): plain floor, each brick held in front of the camera, the camera
over each patch. The truth of every shown frame is its ideal render (flat colours); held-out
frames are those of tests/vision/test_calibrate.py (poses drawn around the same arena).
"""

from __future__ import annotations

import random

import cv2
import numpy as np
import pytest

from nad.services.vision import cli, show_cli
from nad.services.vision.calibrate import CalibrationError, fit
from nad.services.vision.config import load_vision_config
from nad.services.vision.core import VisionCore
from nad.services.vision.in_turn import (
    ShowError,
    color_marks,
    floor_model,
    marks_in_turn,
    region_rects,
)
from nad.services.vision.marks import FLOOR, load_marks, rect_mask
from nad.tools.evaluation.frames import arena_world, label, realistic, score
from nad.tools.evaluation.showing import show_frames
from tests.helpers.commands import run_command
from tests.helpers.scenes import arena_frames

COLORS = {"red", "green", "blue", "lightgreen", "lightblue", "lightyellow"}


def _showing(profile: str, seed: int = 3):
    world = arena_world(seed, 0, realism=profile)
    return world, show_frames(world, random.Random(1), per_color=2)  # turned between the two


@pytest.fixture(scope="module")
def harsh():
    return _showing("harsh")


def _found(shown):
    floor = [(0, shown.floor)]
    frames = [(c, (i + 1, im)) for i, (c, im) in enumerate(shown.shown)]
    return marks_in_turn(floor, frames)


def _fit(shown, found=None):
    found = found or _found(shown)
    images = [shown.floor] + [im for _, im in shown.shown]
    return fit(images, found.by_frame(list(range(len(images)))))


def test_marks_lie_inside_the_shown_colour_and_the_floor(harsh):
    _, shown = harsh
    found = _found(shown)
    assert set(found.pixels) == COLORS | {FLOOR}
    core = VisionCore()
    ideals = [shown.ideal_floor, *shown.ideal]
    names = [FLOOR] + [c for c, _ in shown.shown]
    inside_px: dict[str, list[int]] = {}  # colour -> [marked pixels on it, marked pixels]
    for m in found.marks:
        ideal = ideals[m.frame]
        assert m.color == names[m.frame]
        inside = rect_mask(ideal.shape[:2], m.rect)
        truth = label(core, ideal).truth
        if m.color == FLOOR:  # grey scenery (the far wall looks like floor under harsh)
            own = ~np.any(list(truth.values()), axis=0)
            floor = np.all(ideal == ideal[-1, ideal.shape[1] // 2], axis=2)
            assert floor[inside].mean() >= 0.8
        else:
            own = truth[m.color]
        assert own[inside].mean() >= 0.8, m  # a thin one may reach a blurred edge
        n = inside_px.setdefault(m.color, [0, 0])
        n[0] += int(own[inside].sum())
        n[1] += int(inside.sum())
    for color, (on, total) in inside_px.items():
        assert on >= 0.95 * total, color
    # the region is found, not a speck of it: most of each brick's true pixels are marked
    for i, (color, _) in enumerate(shown.shown):
        true = label(core, shown.ideal[i]).truth[color]
        marked = np.zeros(true.shape, bool)
        for m in found.marks:
            if m.frame == i + 1:
                marked |= rect_mask(true.shape, m.rect)
        assert (marked & true).sum() >= 0.5 * true.sum(), color


def test_found_marks_are_the_same_every_time(harsh):
    _, shown = harsh
    assert _found(shown).marks == _found(shown).marks


# this draw of harsh is test_calibrate.py's; from a showing the fit finds 97-99 % of the bricks
# and patches on such scenes (as from marked frames), measured 97.8 % (webcam), 98.0 % (harsh)
@pytest.mark.parametrize(("profile", "rate"), [("webcam", 0.96), ("harsh", 0.96)])
def test_fit_from_one_showing_finds_the_bricks_and_patches_of_held_out_frames(profile, rate, harsh):
    world, shown = harsh if profile == "harsh" else _showing(profile)
    result = _fit(shown)
    held = arena_frames(3, profile, 240)[40:]  # test_calibrate.py's held-out frames
    got = score(VisionCore(result.config), held, realistic(world))
    assert got.detection_rate >= rate, "\n".join(got.lines())
    assert got.floor_false_rate < 0.01, "\n".join(got.lines())


def test_a_colour_shown_twice_under_two_names_is_refused_naming_both(harsh):
    _, shown = harsh
    green = next(im for c, im in shown.shown if c == "green")
    named = [(c, im) for c, im in shown.shown if c != "lightgreen"] + [("lightgreen", green)]
    frames = [(c, (i + 1, im)) for i, (c, im) in enumerate(named)]
    found = marks_in_turn([(0, shown.floor)], frames)
    images = [shown.floor] + [im for _, (_, im) in frames]
    with pytest.raises(CalibrationError) as err:
        fit(images, found.by_frame(list(range(len(images)))))
    assert set(err.value.colors) == {"green", "lightgreen"}


def test_a_frame_showing_nothing_but_floor_is_refused_naming_the_colour(harsh):
    _, shown = harsh
    with pytest.raises(ShowError) as err:
        color_marks(floor_model(shown.floor), "red", 1, shown.floor.copy())
    assert err.value.colors == ("red",) and "'red'" in str(err.value)
    with pytest.raises(ShowError):
        marks_in_turn([], [("red", (0, shown.floor))])


def test_rectangles_cover_a_region_from_inside_largest_first():
    mask = np.zeros((60, 80), bool)
    mask[10:50, 10:30] = True  # 40 x 20
    mask[10:20, 30:70] = True  # an arm 10 x 40
    rects = region_rects(mask)
    assert rects[0] == (10, 10, 20, 40)
    assert all(mask[y : y + h, x : x + w].all() for x, y, w, h in rects)
    covered = np.zeros(mask.shape, bool)
    for r in rects:
        covered |= rect_mask(mask.shape, r)
    assert covered.sum() == mask.sum()
    assert region_rects(np.zeros((5, 5), bool)) == []


# ---- the command ---------------------------------------------------------------------------
def _run(*argv: str) -> int:
    return run_command(cli.register, argv)


def _write(harsh, tmp_path):
    _, shown = harsh
    cv2.imwrite(str(tmp_path / "floor.png"), shown.floor)
    args = []
    for color in sorted(COLORS):
        folder = tmp_path / color
        folder.mkdir()
        for i, image in enumerate(im for c, im in shown.shown if c == color):
            cv2.imwrite(str(folder / f"{i}.png"), image)
        args += ["--show", f"{color}={folder}"]
    return args


def test_show_command_writes_config_frames_marks_and_masks(harsh, tmp_path, capsys):
    shows = _write(harsh, tmp_path)
    out = tmp_path / "camera.toml"
    assert (
        _run("vision", "show", "--floor", str(tmp_path / "floor.png"), *shows, "--out", str(out))
        == 0
    )
    text = capsys.readouterr().out
    assert "floor pixels taken for a colour" in text and "nad vision calibrate" in text
    config = load_vision_config(out)
    assert {c.name for c in config.colors} == COLORS and config.constancy.enabled
    marks = load_marks(out.with_suffix(".marks.toml"))
    assert {m.color for m in marks} == COLORS | {FLOOR}
    assert cv2.imread(str(out.with_suffix(".masks.png"))) is not None
    # the written frames and marks refit with nad vision calibrate to the same configuration
    again = tmp_path / "again.toml"
    assert (
        _run(
            "vision",
            "calibrate",
            str(tmp_path / "camera-frames"),
            "--marks",
            str(out.with_suffix(".marks.toml")),
            "--out",
            str(again),
        )
        == 0
    )
    assert again.read_text() == out.read_text()


def test_show_command_takes_a_video_per_colour_evenly_spaced(harsh, tmp_path, capsys):
    shows = _write(harsh, tmp_path)
    _, shown = harsh
    red = [im for c, im in shown.shown if c == "red"]
    h, w = red[0].shape[:2]
    video = tmp_path / "red.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (w, h))
    for image in [red[0]] * 4 + [red[1]] * 4:  # 8 frames: the brick held, then turned
        writer.write(image)
    writer.release()
    args = [a if not a.startswith("red=") else f"red={video}" for a in shows]
    out = tmp_path / "camera.toml"
    assert (
        _run(
            "vision",
            "show",
            "--floor",
            str(tmp_path / "floor.png"),
            *args,
            "--per-color",
            "2",
            "--out",
            str(out),
        )
        == 0
    )
    assert "red" in capsys.readouterr().err
    used = [
        cv2.imread(str(p)).astype(int)
        for p in sorted((tmp_path / "camera-frames").glob("*_red_*.png"))
    ]
    assert len(used) == 2  # the first and the last of the 8: held, then turned
    assert np.abs(used[0] - red[0]).mean() < 3 and np.abs(used[1] - red[1]).mean() < 3
    assert load_vision_config(out).color("red") is not None


def test_show_command_refuses_and_rejects_bad_arguments_with_exit_2(harsh, tmp_path, capsys):
    shows = _write(harsh, tmp_path)
    floor = str(tmp_path / "floor.png")
    out = str(tmp_path / "o.toml")
    twins = [
        a
        for pair in zip(shows[::2], shows[1::2], strict=True)
        if not pair[1].startswith("lightgreen=")
        for a in pair
    ]
    twins += ["--show", f"lightgreen={tmp_path / 'green'}"]
    assert _run("vision", "show", "--floor", floor, *twins, "--out", out) == 2
    err = capsys.readouterr().err
    assert "refused" in err and "green" in err and "lightgreen" in err
    assert _run("vision", "show", "--floor", floor, "--show", f"red={floor}", "--out", out) == 2
    assert "'red'" in capsys.readouterr().err  # nothing but floor shown for red
    assert _run("vision", "show", "--floor", floor, "--show", "purple=x.png", "--out", out) == 2
    assert "purple:object" in capsys.readouterr().err
    assert _run("vision", "show", "--floor", floor, "--show", "red", "--out", out) == 2
    assert "COLOR=SOURCE" in capsys.readouterr().err
    assert _run("vision", "show", "--show", f"red={floor}", "--out", out) == 2
    assert "--floor" in capsys.readouterr().err


def test_live_prompts_ask_again_until_the_colour_is_in_view(harsh, monkeypatch, capsys):
    _, shown = harsh
    red = next(im for c, im in shown.shown if c == "red")
    stream = iter([[shown.floor], [shown.floor], [red]])  # red not yet held up, then held up
    answers = iter(["", "", ""])
    monkeypatch.setattr("builtins.input", lambda _prompt="": next(answers))
    base = load_vision_config(None)
    floor, got = show_cli._prompts(["red"], base, lambda: next(stream))
    assert len(floor) == 1 and [c for c, _ in got] == ["red"] and got[0][1] is red
    assert "show it again" in capsys.readouterr().err
