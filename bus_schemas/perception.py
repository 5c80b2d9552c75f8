"""What vision reports."""

from __future__ import annotations

from typing import ClassVar, Literal

import msgspec

from nad.bus_schemas.header import Message

Role = Literal["target", "ground", "none"]
Kind = Literal["object", "ground"]


# Vision's "ahead" strip on the floor (m): this far ahead of the robot's centre, just beyond a
# brick held low between the fingers (whose top hides the floor up to about 0.12 m with the
# shipped camera), and this wide to each side of the axis.
AHEAD_DISTANCE = 0.13
AHEAD_HALF_WIDTH = 0.02


class Detection(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """One region of one colour in a frame: a ground colour's largest; a brick colour's the one
    vision's selection field has its peak on (the largest while it has none).

    color:    the colour (``red``, ``green``, ``blue``, ``lightgreen``, ...).
    kind:     ``object`` (a brick colour) or ``ground`` (a patch colour).
    visible:  a region of that colour is in the frame; the fields below are defaults otherwise.
    angle:    horizontal angle of the region's centroid, rad, counter-clockwise (left) positive.
    distance: floor distance from the robot's centre to the region's lower edge, m (0 when not visible).
    area:     region area as a fraction of the image.
    bottom_row: image row of the lower bound, px (-1 when not visible).
    at_bottom: the region touches the image's bottom edge, so ``distance`` is an upper bound.
    ahead:    (grounds) the region covers the floor strip straight ahead of the gripper, beyond a
              brick held low in it (vision's ahead_distance, 0.13 m from the robot's centre).
    role:     ``target`` or ``ground`` when it is the colour the organization asks for, else ``none``.
    held:     (bricks) no pixels of it in this frame: vision's selection field still holds the
              brick it chose, hidden for a moment; angle and distance are from its last frame.
              A consumer steering by bearings should not take it as a new fix; nothing is
              reported touching (``at_bottom``, ``ahead``) from a memory.
    under:    (grounds) the region flanks the target brick at the image bottom on both sides of
              the bottom row: the floor under that row of the brick is this ground (a patch is
              convex), also when the strip ``ahead`` beyond it is not (a wall past the patch).
    """

    color: str
    kind: Kind
    visible: bool
    angle: float = 0.0
    distance: float = 0.0
    area: float = 0.0
    bottom_row: int = -1
    at_bottom: bool = False
    ahead: bool = False
    role: Role = "none"
    held: bool = False
    under: bool = False


# omit_defaults: an unset optional is left out, never sent as null (Foxglove schemas have no null)
class Detections(Message, frozen=True, kw_only=True, omit_defaults=True):
    """Per-colour detections of one camera frame.

    image_stamp:  ``header.stamp`` of the frame they come from, ns.
    detections:   one entry per colour vision looks for.
    target_color: the target colour vision was told (omitted when none).
    ground_color: the ground colour vision was told (omitted when none).
    """

    SCHEMA: ClassVar[str] = "nad.Detections"
    image_stamp: int
    detections: list[Detection]
    target_color: str | None = None
    ground_color: str | None = None

    def current(self) -> Detections:
        """Only what this frame shows: each held detection (see Detection.held) made invisible."""
        if not any(d.held for d in self.detections):
            return self
        return msgspec.structs.replace(
            self,
            detections=[
                Detection(color=d.color, kind=d.kind, visible=False, role=d.role) if d.held else d
                for d in self.detections
            ],
        )
