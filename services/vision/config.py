"""Colour thresholds of the vision core: defaults in ``default.toml``, overridable per file or dict.

Every wrong field fails with :class:`VisionConfigError` naming the source, the field and what is
allowed, so a typo in a TOML file never turns into a silently blind robot.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from bus_schemas.perception import AHEAD_DISTANCE, AHEAD_HALF_WIDTH
from services.runtime.config_file import read_toml

KINDS = ("object", "ground")
HUE_MAX = 179  # OpenCV stores hue as degrees / 2
CHANNEL_MAX = 255


class VisionConfigError(ValueError):
    """A vision configuration field is invalid; the message names file, field and what is allowed."""


@dataclass(frozen=True)
class ColorSpec:
    """Thresholds of one colour. ``hue`` with lo > hi wraps around 0 (red)."""

    name: str
    kind: str
    hue: tuple[int, int]
    saturation: tuple[int, int]
    value: tuple[int, int]

    @property
    def wraps(self) -> bool:
        return self.hue[0] > self.hue[1]


@dataclass(frozen=True)
class VisionConfig:
    colors: tuple[ColorSpec, ...]
    min_area_px: int = 12
    open_kernel: int = 3
    # A ground region is "ahead" when it covers the floor strip AHEAD_DISTANCE ahead of the
    # robot's centre, AHEAD_HALF_WIDTH to each side (the meaning of Detection.ahead).
    ahead_distance: float = AHEAD_DISTANCE
    ahead_half_width: float = AHEAD_HALF_WIDTH

    def color(self, name: str) -> ColorSpec | None:
        return next((c for c in self.colors if c.name == name), None)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.colors)

    @classmethod
    def default(cls) -> VisionConfig:
        return _default()

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> VisionConfig:
        """Build from a TOML-shaped dict. Colours given replace the defaults of the same name;
        ``replace_colors = true`` at the top level drops the default colours instead."""
        return _parse(data, source, base=None if data.get("replace_colors") else _default())


def load_vision_config(path: str | Path | None) -> VisionConfig:
    """The defaults, overridden by the TOML file at ``path`` (if given)."""
    if path is None:
        return _default()
    return VisionConfig.from_dict(read_toml(path, VisionConfigError), source=str(path))


_default_cache: VisionConfig | None = None


def _default() -> VisionConfig:
    global _default_cache
    if _default_cache is None:
        text = resources.files("services.vision").joinpath("default.toml").read_text("utf-8")
        _default_cache = _parse(tomllib.loads(text), "services/vision/default.toml", base=None)
    return _default_cache


_TOP_FIELDS = ("segmentation", "colors", "replace_colors")
_SEG_FIELDS = ("min_area_px", "open_kernel")
_COLOR_FIELDS = ("kind", "hue", "saturation", "value")


def _parse(data: Any, source: str, base: VisionConfig | None) -> VisionConfig:
    if not isinstance(data, dict):
        raise VisionConfigError(f"{source}: expected a table at the top level")
    _check_keys(data, _TOP_FIELDS, source, "")
    seg = data.get("segmentation", {})
    if not isinstance(seg, dict):
        raise VisionConfigError(f"{source}: field 'segmentation' must be a table")
    _check_keys(seg, _SEG_FIELDS, source, "segmentation.")
    min_area = _int(seg.get("min_area_px", base.min_area_px if base else 12), source,
                    "segmentation.min_area_px", 1, 1_000_000)
    kernel = _int(seg.get("open_kernel", base.open_kernel if base else 3), source,
                  "segmentation.open_kernel", 0, 15)
    colors = {c.name: c for c in base.colors} if base else {}
    table = data.get("colors", {})
    if not isinstance(table, dict):
        raise VisionConfigError(f"{source}: field 'colors' must be a table of colour tables")
    for name, spec in table.items():
        colors[name] = _color(name, spec, source, colors.get(name))
    if not colors:
        raise VisionConfigError(f"{source}: field 'colors' defines no colour")
    return VisionConfig(colors=tuple(colors.values()), min_area_px=min_area, open_kernel=kernel)


def _color(name: str, spec: Any, source: str, base: ColorSpec | None) -> ColorSpec:
    where = f"colors.{name}"
    if not isinstance(spec, dict):
        raise VisionConfigError(f"{source}: field '{where}' must be a table with {_COLOR_FIELDS}")
    _check_keys(spec, _COLOR_FIELDS, source, where + ".")
    missing = [k for k in _COLOR_FIELDS if k not in spec and base is None]
    if missing:
        raise VisionConfigError(f"{source}: field '{where}' lacks {', '.join(missing)}")
    kind = spec.get("kind", base.kind if base else "")
    if kind not in KINDS:
        raise VisionConfigError(f"{source}: field '{where}.kind' is {kind!r}; allowed: {KINDS}")
    hue = _range(spec.get("hue", base.hue if base else None), source, where + ".hue", HUE_MAX, True)
    sat = _range(spec.get("saturation", base.saturation if base else None), source,
                 where + ".saturation", CHANNEL_MAX, False)
    val = _range(spec.get("value", base.value if base else None), source, where + ".value",
                 CHANNEL_MAX, False)
    return ColorSpec(name=name, kind=kind, hue=hue, saturation=sat, value=val)


def _check_keys(table: dict, allowed: tuple[str, ...], source: str, prefix: str) -> None:
    for key in table:
        if key not in allowed:
            raise VisionConfigError(
                f"{source}: unknown field '{prefix}{key}'; allowed: {', '.join(allowed)}"
            )


def _int(value: Any, source: str, field: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise VisionConfigError(f"{source}: field '{field}' is {value!r}; allowed: integer {lo}..{hi}")
    return value


def _range(value: Any, source: str, field: str, top: int, may_wrap: bool) -> tuple[int, int]:
    allowed = f"[lo, hi] integers 0..{top}" + (" (lo > hi wraps around 0)" if may_wrap else ", lo <= hi")
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or any(isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= top for v in value)
        or (not may_wrap and value[0] > value[1])
    ):
        raise VisionConfigError(f"{source}: field '{field}' is {value!r}; allowed: {allowed}")
    return int(value[0]), int(value[1])
