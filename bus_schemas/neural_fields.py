"""What vision's selection fields hold: activation over visual angle, per brick colour."""

from __future__ import annotations

from typing import ClassVar

import msgspec

from nad.bus_schemas.header import Message


class NeuralField(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """One colour's selection field (services/vision/selection.py) after a frame.

    color:      the brick colour it selects among.
    activation: u per node, left (node 0) to right, rounded to 0.01; a peak is where u > 0.
    input:      the input s per node (the colour's pixels per column, saturating), rounded to 0.01.
    peak:       node of the peak (its highest activation above 0), -1 without one.
    held:       the peak outlives its brick's pixels (hidden): vision reports the brick held.
    """

    color: str
    activation: list[float]
    input: list[float]
    peak: int = -1
    held: bool = False


class NeuralFields(Message, frozen=True, kw_only=True):
    """Every selection field of one camera frame.

    image_stamp: ``header.stamp`` of the frame they come from, ns.
    first_angle: visual angle of node 0's centre, rad (left positive; the image's left edge side).
    step:        angle from one node to the next, rad (negative: node n is at first + n * step).
    threshold:   the activation above which a node is in a peak (the sigmoid's midpoint).
    fields:      one per brick colour that has been in view (a field at rest is still listed).
    """

    SCHEMA: ClassVar[str] = "nad.NeuralFields"
    image_stamp: int
    first_angle: float
    step: float
    threshold: float = 0.0
    fields: list[NeuralField] = []
