"""`nad plot` draws vision's selection fields from a recording that holds vision/fields (the
golden run does), and says so when a recording has none."""

from __future__ import annotations

import cv2

import nad.bus_schemas as bus
from nad.services.recorder.reader import open_recording
from nad.tools.commands import recording_plots as rp
from nad.tools.commands.plot_cli import plot_recording
from tests.plots.plot_helpers import GOLDEN, derived_recording, png_size


def test_selection_fields_are_drawn_as_angle_by_time(plotted):
    out, written, warnings, said = plotted  # the golden run records vision/fields
    recording = GOLDEN
    assert warnings == []
    picture = out / "selection_fields.png"
    assert picture in written and f"wrote {picture}" in said
    width, height = png_size(picture)
    image = cv2.imread(str(picture))
    assert image.shape[1::-1] == (width, height) and image.std() > 10
    fields = [
        bus.decode(bus.NeuralFields, m.payload, m.key)
        for m in open_recording(recording)
        if m.key.endswith("/vision/fields")
    ]
    history = rp.field_history(fields)
    t, u, s, held = history["green"]  # task 1A's target: its field forms a peak on it
    assert u.shape == s.shape == (len(t), 60) and (u > 0).any() and (s > 0).any()
    assert (t[1:] >= t[:-1]).all()


def test_a_recording_without_fields_says_so_and_draws_the_rest(tmp_path):
    said: list[str] = []
    recording = derived_recording(
        tmp_path / "run.mcap", lambda m: not m.key.endswith("/vision/fields")
    )
    written, warnings = plot_recording(
        recording, tmp_path / "out", say=said.append, warn_to=lambda _: None
    )
    assert warnings == [] and not (tmp_path / "out" / "selection_fields.png").exists()
    assert any("vision/fields" in line and "not drawn" in line for line in said)
    assert len(written) == 6  # the paper's five and the scene memory
