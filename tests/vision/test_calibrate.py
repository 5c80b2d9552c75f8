"""Calibration from marked frames (``nad vision calibrate``) and checking on labelled ones.

The scene is a generated arena under one draw of the ``harsh`` realism profile (its camera,
lighting and tinted lamp as the simulator applies them); marks are what a user would draw:
a square inside each colour's region in the <= 5 frames where it is largest, and inside plain
floor in 5 frames. The truth of every frame comes from its ideal render.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.services.vision import cli
from nad.services.vision.calibrate import CalibrationError, check, fit
from nad.services.vision.config import load_vision_config
from nad.services.vision.core import VisionCore
from nad.services.vision.marks import FLOOR, Mark, MarksError, load_marks, write_marks
from nad.tools.evaluation.frames import arena_world, realistic, score, user_marks
from tests.helpers.commands import run_command
from tests.helpers.scenes import arena_frames

MARKED, HELD_OUT = 40, 200  # frames to choose the marks from; held-out frames scored


@pytest.fixture(scope="module")
def scene():
    world = arena_world(3, 0, realism="harsh")  # one draw: exposure 0.86, blur 1.56 px, JPEG 64
    frames = list(arena_frames(3, "harsh", MARKED + HELD_OUT))  # test_in_turn.py's too
    deliver = realistic(world)
    images = [deliver(f) for f in frames]
    return frames, images


def test_fit_from_five_marked_frames_per_colour_finds_the_held_out_bricks_and_patches(scene):
    frames, images = scene
    marks = user_marks(frames[:MARKED], per_color=5)
    per_color = {}
    for ms in marks.values():
        for m in ms:
            per_color[m.color] = per_color.get(m.color, 0) + 1
    assert set(per_color) == {
        "red",
        "green",
        "blue",
        "lightgreen",
        "lightblue",
        "lightyellow",
        FLOOR,
    }
    assert max(per_color.values()) <= 5
    result = fit(images[:MARKED], marks)
    held = frames[MARKED:]
    by_id = {id(f): im for f, im in zip(frames[MARKED:], images[MARKED:], strict=True)}
    got = score(VisionCore(result.config), held, lambda f: by_id[id(f)])
    assert got.detection_rate >= 0.98, "\n".join(got.lines())
    assert got.floor_false_rate < 0.01, "\n".join(got.lines())
    assert len(set(result.config.constancy.floor_bgr)) == 1  # fitted to a neutral floor


def test_two_colours_that_cannot_be_told_apart_are_refused_by_name(scene):
    frames, images = scene
    marks = user_marks(frames[:MARKED], per_color=3)
    # the green brick's squares marked once more as lightgreen: the same pixels, two colours
    twins = {
        i: ms + [Mark(i, "lightgreen", m.rect) for m in ms if m.color == "green"]
        for i, ms in marks.items()
    }
    with pytest.raises(CalibrationError) as err:
        fit(images[:MARKED], twins)
    assert set(err.value.colors) == {"green", "lightgreen"}
    assert "green" in str(err.value) and "lightgreen" in str(err.value)


def _run(*argv: str) -> int:
    return run_command(cli.register, argv)


def test_calibrate_and_check_commands_write_config_masks_and_report(scene, tmp_path, capsys):
    frames, images = scene
    n = 16
    paths = []
    for i in range(n):
        p = tmp_path / "frames" / f"frame_{i:03d}.png"
        p.parent.mkdir(exist_ok=True)
        cv2.imwrite(str(p), images[i])
        paths.append(str(p))
    marks = [
        Mark(paths[i], m.color, m.rect) for i, ms in user_marks(frames[:n], 3).items() for m in ms
    ]
    marks_file = tmp_path / "marks.toml"
    write_marks(marks_file, marks)
    assert len(load_marks(marks_file)) == len(marks)
    out = tmp_path / "camera.toml"
    assert _run("vision", "calibrate", "--marks", str(marks_file), "--out", str(out)) == 0
    text = capsys.readouterr().out
    assert "floor pixels taken for a colour" in text
    config = load_vision_config(out)  # the written file is a valid configuration
    assert config.constancy.enabled and len(set(config.constancy.floor_bgr)) == 1
    masks = cv2.imread(str(out.with_suffix(".masks.png")))
    assert masks is not None and masks.shape[0] > images[0].shape[0]
    assert (
        _run(
            "vision",
            "check",
            str(tmp_path / "frames"),
            "--labels",
            str(marks_file),
            "--config",
            str(out),
        )
        == 0
    )
    report = capsys.readouterr().out
    assert "lightblue" in report and f"{n} frames" not in report  # only labelled frames count
    result = check(
        config,
        images[:n],
        {i: [Mark(i, m.color, m.rect) for m in ms] for i, ms in user_marks(frames[:n], 3).items()},
    )
    assert sum(result.found.values()) >= 0.9 * sum(result.marked.values())


def test_refusal_and_bad_marks_exit_2_naming_what(scene, tmp_path, capsys):
    frames, images = scene
    image = tmp_path / "f.png"
    cv2.imwrite(str(image), images[0])
    bad = tmp_path / "bad.toml"
    bad.write_text('[[mark]]\nframe = "f.png"\ncolor = "red"\nrect = [1, 2, 3]\n')
    assert _run("vision", "calibrate", "--marks", str(bad), "--out", str(tmp_path / "o.toml")) == 2
    assert "mark[0]" in capsys.readouterr().err
    outside = tmp_path / "outside.toml"
    outside.write_text('[[mark]]\nframe = "f.png"\ncolor = "red"\nrect = [150, 2, 30, 3]\n')
    assert (
        _run("vision", "calibrate", "--marks", str(outside), "--out", str(tmp_path / "o.toml")) == 2
    )
    assert "reaches outside" in capsys.readouterr().err
    with pytest.raises(MarksError):
        load_marks(tmp_path / "none.toml")
    i, blue = next(
        (i, m) for i, ms in user_marks(frames[:MARKED], 1).items() for m in ms if m.color == "blue"
    )
    cv2.imwrite(str(image), images[i])
    twins = tmp_path / "twins.toml"
    write_marks(
        twins, [Mark(str(image), "blue", blue.rect), Mark(str(image), "lightblue", blue.rect)]
    )
    assert (
        _run("vision", "calibrate", "--marks", str(twins), "--out", str(tmp_path / "o.toml")) == 2
    )
    err = capsys.readouterr().err
    assert "refused" in err and "blue" in err and "lightblue" in err


def test_marking_in_the_terminal_writes_a_marks_file(tmp_path, monkeypatch, capsys):
    image = tmp_path / "f.png"
    cv2.imwrite(str(image), np.full((12, 16, 3), 128, np.uint8))
    answers = iter(["red 1 2 3 4", "blue 15 0 5 5", "undo", "floor 0 0 4 4", "quit"])
    monkeypatch.setattr("builtins.input", lambda _prompt="": next(answers))
    out = tmp_path / "marks.toml"
    assert _run("vision", "mark", str(image), "--out", str(out)) == 0
    text = capsys.readouterr().out
    assert "\x1b[38;2;128;128;128m" in text  # the frame, in 24-bit colour
    assert "expected COLOR X Y W H" in text  # blue's rectangle reaches outside the 16x12 frame
    marks = load_marks(out)
    assert [(m.color, m.rect) for m in marks] == [("floor", (0, 0, 4, 4))]  # red undone
