"""Where a generated arena's target starts (``nad sim generate --placement``), in a module of
its own that imports nothing: ``nad --help`` offers them without importing the generator."""

PLACEMENTS = (
    "anywhere",
    "in-view",
    "out-of-view",
    "behind-obstacle",
    "at-gripper",
    "in-gripper",
    "walled-in",
)
