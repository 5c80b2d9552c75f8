"""`nad plot` draws vision's selection fields from a recording that holds vision/fields."""

from __future__ import annotations

import cv2
import msgspec

import nad.bus_schemas as bus
from nad.services.recorder.reader import info, open_recording
from nad.services.recorder.run_metadata import RUN_METADATA
from nad.services.recorder.writer import RecordingWriter
from nad.services.vision.core import VisionCore, image_from_message
from nad.tools.commands import recording_plots as rp
from nad.tools.commands.plot_cli import plot_recording
from tests.plots.plot_helpers import GOLDEN, png_size


def _with_fields(path):
    """The golden recording plus the vision/fields a vision core makes of its camera frames."""
    core = VisionCore()
    with RecordingWriter(path, metadata=dict(info(GOLDEN).metadata[RUN_METADATA])) as writer:
        seq = 0
        for m in open_recording(GOLDEN, order="log_time"):
            writer.write(m.key, m.payload, m.publish_time)
            if not m.key.endswith("/camera/image"):
                continue
            frame = bus.decode(bus.CameraImage, m.payload, m.key)
            core.process(
                image_from_message(frame), frame.camera, "green", "lightblue", frame.header.stamp
            )
            msg = msgspec.structs.replace(
                core.selection.message(frame.header.stamp),
                header=bus.Header(stamp=frame.header.stamp, seq=seq, source="vision"),
            )
            writer.write(
                m.key.replace("camera/image", "vision/fields"), bus.encode(msg), m.publish_time
            )
            seq += 1
    return path


def test_selection_fields_are_drawn_as_angle_by_time(tmp_path):
    recording = _with_fields(tmp_path / "run.mcap")
    said: list[str] = []
    written, warnings = plot_recording(
        recording, tmp_path / "out", say=said.append, warn_to=lambda _: None
    )
    assert warnings == []
    picture = tmp_path / "out" / "selection_fields.png"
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
    written, warnings = plot_recording(
        GOLDEN, tmp_path / "out", say=said.append, warn_to=lambda _: None
    )
    assert warnings == [] and not (tmp_path / "out" / "selection_fields.png").exists()
    assert any("vision/fields" in line and "not drawn" in line for line in said)
    assert len(written) == 5
