"""``nad vision`` subcommands, called through their argparse registration."""

from __future__ import annotations

import json

import cv2

from nad.services.vision import cli, default_camera_model
from tests.helpers.commands import run_command
from tests.vision.synthetic_camera import RED, Box, render


def _run(*argv: str) -> int:
    return run_command(cli.register, argv)


def test_detect_prints_json_and_writes_debug_picture(tmp_path, capsys):
    image = tmp_path / "frame.png"
    cv2.imwrite(str(image), render(default_camera_model(), [Box(0.15, 0.0, 0.025, RED)]))
    debug = tmp_path / "debug.png"
    assert (
        _run(
            "vision",
            "detect",
            str(image),
            "--target",
            "red",
            "--visible-only",
            "--debug-out",
            str(debug),
        )
        == 0
    )
    row = json.loads(capsys.readouterr().out)
    assert [d["color"] for d in row["detections"]] == ["red"]
    assert row["detections"][0]["role"] == "target"
    assert 0.12 < row["detections"][0]["distance_m"] < 0.15
    assert cv2.imread(str(debug)).shape == (480, 640, 3)


def test_detect_reports_unreadable_files_and_bad_config(tmp_path, capsys):
    missing = tmp_path / "none.png"
    assert _run("vision", "detect", str(missing)) == 1
    assert "not a readable image" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[colors.red]\nhue = 3\n")
    assert _run("vision", "colors", "--config", str(bad)) == 2
    assert "colors.red.hue" in capsys.readouterr().err
    assert _run("vision", "colors") == 0
    assert "lightyellow" in capsys.readouterr().out
