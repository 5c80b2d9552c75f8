"""Colour thresholds of the vision core: defaults in ``default.toml``, overridable per file or dict.

Every wrong field fails with :class:`VisionConfigError` naming the source, the field and what is
allowed, so a typo in a TOML file never turns into a silently blind robot.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, TypeVar, get_args

import msgspec

from nad.bus_schemas.perception import AHEAD_DISTANCE, AHEAD_HALF_WIDTH, Kind
from nad.services.runtime.config_file import ProblemError, decode, one_of, read_toml
from nad.services.vision.constancy import ConstancyConfig, DenoiseConfig
from nad.services.vision.selection import SelectionConfig, SelectionConfigError, memory_tau
from nad.services.vision.temporal import TemporalConfig

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

KINDS: tuple[str, ...] = get_args(Kind)  # ("object", "ground"), in the errors' order
HUE_MAX = 179  # OpenCV stores hue as degrees / 2
CHANNEL_MAX = 255
T = TypeVar("T")
D = TypeVar("D", bound="DataclassInstance")  # a dataclass: _merged reads its fields


class VisionConfigError(ValueError):
    """A vision configuration field is invalid; the message names file, field and what is allowed."""


@dataclass(frozen=True)
class ColorSpec:
    """Thresholds of one colour. ``hue`` with lo > hi wraps around 0 (red)."""

    name: str
    kind: Kind
    hue: tuple[int, int]
    saturation: tuple[int, int]
    value: tuple[int, int]

    @property
    def wraps(self) -> bool:
        return self.hue[0] > self.hue[1]


@dataclass(frozen=True)
class VisionConfig:
    """The vision core's whole configuration: the colours' thresholds, blob size and opening
    kernel, the floor strip that makes a ground region "ahead", and the constancy, denoise and
    temporal stages, and the selection fields of the brick colours."""

    colors: tuple[ColorSpec, ...]
    min_area_px: int = 12
    open_kernel: int = 3
    # A ground region is "ahead" when it covers the floor strip AHEAD_DISTANCE ahead of the
    # robot's centre, AHEAD_HALF_WIDTH to each side (the meaning of Detection.ahead).
    ahead_distance: float = AHEAD_DISTANCE
    ahead_half_width: float = AHEAD_HALF_WIDTH
    # A ground region is "under" the target brick at the image bottom when, on the bottom row, it
    # covers under_width of the image's width on each side of the brick, under_gap beyond its
    # edge (the blurred rim a camera leaves around it; the meaning of Detection.under).
    under_gap: float = 0.02
    under_width: float = 0.04
    constancy: ConstancyConfig = field(default_factory=ConstancyConfig)
    denoise: DenoiseConfig = field(default_factory=DenoiseConfig)
    temporal: TemporalConfig = field(default_factory=TemporalConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)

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
        replace = isinstance(data, dict) and data.get("replace_colors") is True
        return _parse(data, source, base=None if replace else _default())


def load_vision_config(path: str | Path | None) -> VisionConfig:
    """The defaults, overridden by the TOML file at ``path`` (if given)."""
    if path is None:
        return _default()
    return VisionConfig.from_dict(read_toml(path, VisionConfigError), source=str(path))


_default_cache: VisionConfig | None = None


def _default() -> VisionConfig:
    global _default_cache
    if _default_cache is None:
        text = resources.files("nad.services.vision").joinpath("default.toml").read_text("utf-8")
        _default_cache = _parse(tomllib.loads(text), "services/vision/default.toml", base=None)
    return _default_cache


Hue = Annotated[int, msgspec.Meta(ge=0, le=HUE_MAX)]
Channel = Annotated[int, msgspec.Meta(ge=0, le=CHANNEL_MAX)]
if TYPE_CHECKING:  # a Literal built at run time (its errors list KINDS in order): to mypy, Kind
    KindField = Kind
else:
    KindField = one_of(KINDS)


# The file's shape. A field left out (None) keeps the base configuration's value.
class _Segmentation(msgspec.Struct, forbid_unknown_fields=True):
    min_area_px: Annotated[int, msgspec.Meta(ge=1, le=1_000_000)] | None = None
    open_kernel: Annotated[int, msgspec.Meta(ge=0, le=15)] | None = None


Fraction = Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]


class _Constancy(msgspec.Struct, forbid_unknown_fields=True):
    enabled: bool | None = None
    floor_bgr: tuple[Channel, Channel, Channel] | None = None
    max_cast: Annotated[float, msgspec.Meta(gt=0.0, le=1.5)] | None = None
    smoothing: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] | None = None
    dead_zone: Annotated[float, msgspec.Meta(ge=0.0, le=0.5)] | None = None
    min_floor_fraction: Fraction | None = None
    prior: Annotated[float, msgspec.Meta(gt=0.0, le=10.0)] | None = None
    hold: Annotated[float, msgspec.Meta(ge=0.0, le=10.0)] | None = None
    local: bool | None = None
    local_cells: (
        tuple[Annotated[int, msgspec.Meta(ge=1, le=40)], Annotated[int, msgspec.Meta(ge=1, le=30)]]
        | None
    ) = None
    local_reach: Annotated[float, msgspec.Meta(gt=0.0, le=1.5)] | None = None


class _Denoise(msgspec.Struct, forbid_unknown_fields=True):
    enabled: bool | None = None
    min_sigma: Annotated[float, msgspec.Meta(ge=0.0, le=255.0)] | None = None
    kernel: Literal[3, 5] | None = None
    smoothing: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] | None = None
    rim_px: Annotated[int, msgspec.Meta(ge=0, le=10)] | None = None
    min_ground_area_px: Annotated[int, msgspec.Meta(ge=1, le=1_000_000)] | None = None
    min_ground_floor_m2: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)] | None = None
    max_flat: Fraction | None = None


class _Temporal(msgspec.Struct, forbid_unknown_fields=True):
    enabled: bool | None = None
    appear: Annotated[int, msgspec.Meta(ge=1, le=30)] | None = None
    window: Annotated[int, msgspec.Meta(ge=1, le=30)] | None = None
    confident_area_px: Annotated[int, msgspec.Meta(ge=0, le=1_000_000)] | None = None
    camera_ground_appear: Annotated[int, msgspec.Meta(ge=0, le=30)] | None = None
    camera_ground_window: Annotated[int, msgspec.Meta(ge=1, le=30)] | None = None


Seconds = Annotated[float, msgspec.Meta(gt=0.0, le=60.0)]


class _Selection(msgspec.Struct, forbid_unknown_fields=True):
    enabled: bool | None = None
    resolution_deg: Annotated[float, msgspec.Meta(ge=0.25, le=10.0)] | None = None
    tau_s: Annotated[float, msgspec.Meta(ge=0.005, le=5.0)] | None = None
    resting: Annotated[float, msgspec.Meta(ge=-20.0, lt=0.0)] | None = None
    beta: Annotated[float, msgspec.Meta(gt=0.0, le=100.0)] | None = None
    excitation: Annotated[float, msgspec.Meta(ge=0.0, le=20.0)] | None = None
    excitation_width_deg: Annotated[float, msgspec.Meta(gt=0.0, le=30.0)] | None = None
    inhibition: Annotated[float, msgspec.Meta(ge=0.0, le=20.0)] | None = None
    input_gain: Annotated[float, msgspec.Meta(gt=0.0, le=50.0)] | None = None
    saturation_px: Annotated[float, msgspec.Meta(gt=0.0, le=10_000.0)] | None = None
    memory_gain: Annotated[float, msgspec.Meta(ge=0.0, le=50.0)] | None = None
    memory_build_s: Seconds | None = None
    hold_s: Annotated[float, msgspec.Meta(ge=0.1, le=30.0)] | None = None
    track_deg: Annotated[float, msgspec.Meta(ge=0.0, le=90.0)] | None = None
    max_gap_s: Seconds | None = None
    nominal_dt_s: Annotated[float, msgspec.Meta(gt=0.0, le=1.0)] | None = None


class _Color(msgspec.Struct, forbid_unknown_fields=True):
    kind: KindField | None = None
    hue: tuple[Hue, Hue] | None = None
    saturation: tuple[Channel, Channel] | None = None
    value: tuple[Channel, Channel] | None = None


class _File(msgspec.Struct, forbid_unknown_fields=True):
    segmentation: _Segmentation = msgspec.field(default_factory=_Segmentation)
    constancy: _Constancy = msgspec.field(default_factory=_Constancy)
    denoise: _Denoise = msgspec.field(default_factory=_Denoise)
    temporal: _Temporal = msgspec.field(default_factory=_Temporal)
    selection: _Selection = msgspec.field(default_factory=_Selection)
    colors: dict[str, Any] = {}  # each colour decoded alone, so that errors can name it
    replace_colors: bool = False


def _decode(data: Any, type_: type[T], source: str, prefix: str = "") -> T:
    try:
        return decode(data, type_)
    except ProblemError as err:
        p = err.problem
        field = ".".join(filter(None, (prefix, p.field)))
        if p.kind == "unknown":
            raise VisionConfigError(
                f"{source}: unknown field '{field}'; allowed: {p.allowed}"
            ) from None
        raise VisionConfigError(
            f"{source}: field '{field}' is {p.value!r}; allowed: {p.allowed}"
        ) from None


def _parse(data: Any, source: str, base: VisionConfig | None) -> VisionConfig:
    if not isinstance(data, dict):
        raise VisionConfigError(f"{source}: expected a table at the top level")
    file = _decode(data, _File, source)
    seg = file.segmentation
    min_area = seg.min_area_px if seg.min_area_px is not None else base.min_area_px if base else 12
    kernel = seg.open_kernel if seg.open_kernel is not None else base.open_kernel if base else 3
    colors = {c.name: c for c in base.colors} if base else {}
    for name, spec in file.colors.items():
        colors[name] = _color(
            name, _decode(spec, _Color, source, f"colors.{name}"), source, colors.get(name)
        )
    if not colors:
        raise VisionConfigError(f"{source}: field 'colors' defines no colour")
    constancy = _merged(file.constancy, base.constancy if base else ConstancyConfig())
    denoise = _merged(file.denoise, base.denoise if base else DenoiseConfig())
    temporal = _merged(file.temporal, base.temporal if base else TemporalConfig())
    if temporal.appear > temporal.window:
        raise VisionConfigError(
            f"{source}: field 'temporal.appear' is {temporal.appear}; "
            f"allowed: at most temporal.window ({temporal.window})"
        )
    if temporal.camera_ground_appear > temporal.camera_ground_window:
        raise VisionConfigError(
            f"{source}: field 'temporal.camera_ground_appear' is "
            f"{temporal.camera_ground_appear}; allowed: at most temporal.camera_ground_window "
            f"({temporal.camera_ground_window})"
        )
    selection = _merged(file.selection, base.selection if base else SelectionConfig())
    if selection.enabled:
        try:
            memory_tau(selection)  # the field must select one peak and hold it: checked here
        except SelectionConfigError as err:
            raise VisionConfigError(f"{source}: {err}") from None
    return VisionConfig(
        colors=tuple(colors.values()),
        min_area_px=min_area,
        open_kernel=kernel,
        constancy=constancy,
        denoise=denoise,
        temporal=temporal,
        selection=selection,
    )


def _merged(given: msgspec.Struct, base: D) -> D:
    """``base`` with the fields the file gives (not None) replaced."""
    changes = {
        f.name: getattr(given, f.name)
        for f in fields(base)
        if getattr(given, f.name, None) is not None
    }
    return replace(base, **changes)


def _color(name: str, spec: _Color, source: str, base: ColorSpec | None) -> ColorSpec:
    fields = {k: getattr(spec, k) for k in spec.__struct_fields__}
    if base is None and None in fields.values():
        missing = ", ".join(k for k, v in fields.items() if v is None)
        raise VisionConfigError(f"{source}: field 'colors.{name}' lacks {missing}")
    merged = {k: getattr(base, k) if v is None else v for k, v in fields.items()}
    for key in ("saturation", "value"):  # only hue may wrap around
        lo, hi = merged[key]
        if lo > hi:
            raise VisionConfigError(
                f"{source}: field 'colors.{name}.{key}' is {[lo, hi]!r}; allowed: "
                f"[lo, hi] integers 0..{CHANNEL_MAX}, lo <= hi"
            )
    return ColorSpec(name=name, **merged)
