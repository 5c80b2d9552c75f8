"""Realism as data: what the simulated world does that an ideal one does not.

A :class:`Realism` has five sections (camera, lighting, ir, wheels, link). Every field's default
is today's ideal world, and an effect whose fields all hold their defaults is not computed at
all, so the ``ideal`` profile gives bit-identical runs. A field in a profile is a number (fixed)
or a range ``[lo, hi]`` drawn once per run from the scenario seed (:meth:`Realism.draw`);
per-sensor fields also take a list of 8 numbers. Per-frame / per-tick noise comes from seeded
generators made by :func:`stream`, one per effect and robot, so switching one effect on never
changes another's random numbers.
"""

from __future__ import annotations

import functools
import math
import zlib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nad.sim.fields import ScenarioError, read_toml_file

if TYPE_CHECKING:
    import numpy as np

PROFILE_DIR = Path(__file__).with_name("profiles")
N_SENSORS = 8
_REALISM_ENTROPY = 0x5EA11C  # keeps realism streams apart from the scenario's IR noise streams

Value = Any  # float | int | (lo, hi) | per-sensor tuple of 8


class RealismError(ScenarioError):
    """A realism table or profile that cannot be used; the message names the field."""


@dataclass(frozen=True)
class Field:
    """How one parameter is read: bounds, whether it is an integer or per IR sensor."""

    lo: float
    hi: float
    integer: bool = False
    per_sensor: bool = False


def _f(
    default: float, lo: float, hi: float, *, integer: bool = False, per_sensor: bool = False
) -> Any:
    return field(default=default, metadata={"spec": Field(lo, hi, integer, per_sensor)})


@dataclass(frozen=True)
class CameraRealism:
    """Camera effects a profile may set: exposure and its drift, white balance, vignetting,
    blur, noise, JPEG compression and dropped or late frames (identity by default)."""

    exposure: Value = _f(1.0, 0.05, 20.0)  # gain on every pixel, per run
    exposure_drift: Value = _f(0.0, 0.0, 1.0)  # relative std of the slow auto-exposure drift
    exposure_tau: Value = _f(2.0, 0.01, 600.0)  # s, its time constant
    wb_blue: Value = _f(1.0, 0.2, 5.0)  # white-balance gain per channel
    wb_green: Value = _f(1.0, 0.2, 5.0)
    wb_red: Value = _f(1.0, 0.2, 5.0)
    vignetting: Value = _f(0.0, 0.0, 1.0)  # relative darkening at the image corners
    blur_sigma: Value = _f(0.0, 0.0, 10.0)  # px, defocus (Gaussian)
    exposure_time: Value = _f(0.0, 0.0, 0.2)  # s, shutter time: motion blur when turning
    noise_sigma: Value = _f(0.0, 0.0, 100.0)  # grey levels (of 255), per pixel and channel
    row_noise: Value = _f(0.0, 0.0, 50.0)  # grey levels, one offset per row and frame
    jpeg_quality: Value = _f(0, 0, 100, integer=True)  # 0: no compression, else cv2 JPEG quality
    drop_rate: Value = _f(0.0, 0.0, 0.9)  # probability a frame is dropped
    late_rate: Value = _f(0.0, 0.0, 0.9)  # probability a frame comes a tick late


@dataclass(frozen=True)
class LightingRealism:
    """Lighting of the arena: intensity, a gradient, a tinted second light, floor texture and
    stains, the direction the faces of things are lit from (uniform light by default)."""

    intensity: Value = _f(1.0, 0.05, 20.0)  # main light, relative to today's
    gradient: Value = _f(0.0, 0.0, 1.0)  # relative change centre -> edge
    gradient_direction: Value = _f(
        0.0, -2 * math.pi, 2 * math.pi
    )  # rad, arena frame: brighter side
    tint_strength: Value = _f(0.0, 0.0, 2.0)  # second light at its centre, relative
    tint_blue: Value = _f(1.0, 0.0, 3.0)  # its colour (per channel)
    tint_green: Value = _f(1.0, 0.0, 3.0)
    tint_red: Value = _f(1.0, 0.0, 3.0)
    tint_x: Value = _f(0.5, -1.0, 2.0)  # its centre, fraction of the arena width
    tint_y: Value = _f(0.5, -1.0, 2.0)  # ... and depth
    tint_radius: Value = _f(0.3, 0.01, 10.0)  # m, Gaussian fall-off
    floor_texture: Value = _f(0.0, 0.0, 0.5)  # relative amplitude of low-frequency texture
    floor_texture_scale: Value = _f(0.15, 0.01, 2.0)  # m, its typical wavelength
    stains: Value = _f(0, 0, 50, integer=True)  # number of dark stains on the floor
    stain_radius: Value = _f(0.04, 0.005, 0.5)  # m
    stain_darkness: Value = _f(0.0, 0.0, 1.0)  # relative darkening at a stain's centre
    shading_turn: Value = _f(0.0, -2 * math.pi, 2 * math.pi)  # rad: the light on the faces of
    #                      bricks, obstacles and walls turned from today's direction


@dataclass(frozen=True)
class IRRealism:
    """IR effects: reflectance per surface, ambient light and per-sensor gain and offset
    (ideal sensors by default)."""

    reflect_wall: Value = _f(1.0, 0.0, 2.0)  # IR reflectance relative to white paper
    reflect_obstacle: Value = _f(1.0, 0.0, 2.0)
    reflect_robot: Value = _f(1.0, 0.0, 2.0)
    reflect_red: Value = _f(1.0, 0.0, 2.0)
    reflect_green: Value = _f(1.0, 0.0, 2.0)
    reflect_blue: Value = _f(1.0, 0.0, 2.0)
    ambient: Value = _f(0.0, 0.0, 1023.0)  # counts added by ambient IR light
    sensor_gain: Value = _f(1.0, 0.0, 5.0, per_sensor=True)  # per-sensor sensitivity
    sensor_offset: Value = _f(0.0, -500.0, 500.0, per_sensor=True)  # per-sensor offset, counts


@dataclass(frozen=True)
class WheelsRealism:
    """Wheel effects: slip (mean and per-tick noise) and the motor's lag (none by default)."""

    slip: Value = _f(0.0, 0.0, 0.9)  # mean fraction of wheel speed lost
    slip_noise: Value = _f(0.0, 0.0, 0.5)  # its std per wheel and tick
    motor_lag: Value = _f(0.0, 0.0, 2.0)  # s, speed controller's first-order time constant


@dataclass(frozen=True)
class LinkRealism:
    """Command link effects: a fixed delay in ticks and a chance of one tick more (none by default)."""

    delay: Value = _f(0, 0, 10, integer=True)  # ticks from sensors to applied command
    jitter: Value = _f(0.0, 0.0, 1.0)  # probability a command takes a tick longer


SECTIONS: dict[str, type] = {
    "camera": CameraRealism,
    "lighting": LightingRealism,
    "ir": IRRealism,
    "wheels": WheelsRealism,
    "link": LinkRealism,
}


def _spec(f) -> Field:
    return f.metadata["spec"]


def stream(seed: int, name: str, robot: int = 0) -> np.random.Generator:
    """The generator of one effect (``'camera.noise'``) of one robot (its index in the file):
    independent of every other effect's, and of the scenario's IR noise."""
    import numpy as np  # here: reading a scenario file needs no numpy

    key = zlib.crc32(name.encode())
    return np.random.default_rng(np.random.SeedSequence([seed, _REALISM_ENTROPY, key, robot]))


def _is_range(v: Value) -> bool:
    return isinstance(v, tuple) and len(v) == 2


def _draw_value(v: Value, spec: Field, rng_of) -> Value:
    if not _is_range(v) or v[0] == v[1]:
        return v[0] if _is_range(v) else v
    lo, hi = v
    rng = rng_of()
    if spec.per_sensor:
        return tuple(float(x) for x in rng.uniform(lo, hi, size=N_SENSORS))
    if spec.integer:
        return int(rng.integers(lo, hi, endpoint=True))
    return float(rng.uniform(lo, hi))


@dataclass(frozen=True)
class Realism:
    """The five sections; ``profile`` names where it came from (for messages and files)."""

    camera: CameraRealism = CameraRealism()
    lighting: LightingRealism = LightingRealism()
    ir: IRRealism = IRRealism()
    wheels: WheelsRealism = WheelsRealism()
    link: LinkRealism = LinkRealism()
    profile: str = "ideal"

    def draw(self, seed: int) -> Realism:
        """Every range replaced by one value drawn from ``seed`` (each field from its own
        stream); fixed values stay, so drawing a drawn Realism changes nothing."""
        out = {}
        for name in SECTIONS:
            section = getattr(self, name)
            values = {
                f.name: _draw_value(
                    getattr(section, f.name),
                    _spec(f),
                    lambda n=f"draw.{name}.{f.name}": stream(seed, n),
                )
                for f in fields(section)
            }
            out[name] = replace(section, **values)
        return replace(self, **out)

    @property
    def drawn(self) -> bool:
        """No ranges left (what the simulator runs with)."""
        return all(
            not _is_range(getattr(getattr(self, s), f.name))
            for s in SECTIONS
            for f in fields(getattr(self, s))
        )

    def is_ideal(self, section: str | None = None) -> bool:
        """Every field of ``section`` (or of all) at today's ideal value."""
        names = SECTIONS if section is None else (section,)
        ideal = IDEAL
        return all(getattr(self, n) == getattr(ideal, n) for n in names)

    def table(self) -> dict[str, dict[str, Value]]:
        """The fields that differ from ideal, section -> field -> value (TOML-ready)."""
        out: dict[str, dict[str, Value]] = {}
        for name in SECTIONS:
            section, base = getattr(self, name), getattr(IDEAL, name)
            diff = {
                f.name: _plain(getattr(section, f.name))
                for f in fields(section)
                if getattr(section, f.name) != getattr(base, f.name)
            }
            if diff:
                out[name] = diff
        return out

    def toml(self, note: str | None = None) -> str:
        """A ``[realism]`` table holding this realism exactly: ``profile`` says where it came
        from, and every field of every section is written, so the file does not depend on the
        profile's file staying as it is."""
        lines = [f"# {note}"] if note else []
        lines += ["[realism]", f"profile = {_toml_str(self.profile)}"]
        for name in SECTIONS:
            section = getattr(self, name)
            lines.append(f"\n[realism.{name}]")
            lines += [
                f"{f.name} = {_toml_value(_plain(getattr(section, f.name)))}"
                for f in fields(section)
            ]
        return "\n".join(lines) + "\n"


def _toml_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _plain(v: Value) -> Value:
    return list(v) if isinstance(v, tuple) else v


def _toml_value(v: Value) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        raise TypeError("no booleans in realism tables")
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


IDEAL = Realism()


# ---- reading --------------------------------------------------------------------------------
def _number(v: Any, where: str, spec: Field) -> float | int:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        kind = "an integer" if spec.integer else "a number"
        raise RealismError(f"{where}: must be {kind} or a range [lo, hi], got {v!r}")
    if spec.integer and not float(v).is_integer():
        raise RealismError(f"{where}: must be an integer, got {v!r}")
    lo, hi = spec.lo, spec.hi
    if v < lo:
        raise RealismError(f"{where}: must be >= {_num(lo)}, got {v!r}")
    if v > hi:
        raise RealismError(f"{where}: must be <= {_num(hi)}, got {v!r}")
    return int(v) if spec.integer else float(v)


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.4g}"


def _value(v: Any, where: str, spec: Field) -> Value:
    if isinstance(v, list):
        items = tuple(_number(x, where, spec) for x in v)
        if len(items) == 2:
            if items[0] > items[1]:
                raise RealismError(
                    f"{where}: a range must be [lo, hi] with lo <= hi, got {list(items)!r}"
                )
            return items
        if spec.per_sensor and len(items) == N_SENSORS:
            return items
        per = f", or a list of {N_SENSORS} values (one per sensor)" if spec.per_sensor else ""
        raise RealismError(
            f"{where}: a list must be a range [lo, hi]{per}, got {len(items)} values"
        )
    return _number(v, where, spec)


def _section(cls: type, base: Any, table: Any, where: str) -> Any:
    if not isinstance(table, dict):
        raise RealismError(f"{where}: must be a table, got {table!r}")
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, v in table.items():
        if key not in known:
            raise RealismError(f"{where}.{key}: unknown field; allowed: {', '.join(known)}")
        values[key] = _value(v, f"{where}.{key}", _spec(known[key]))
    return replace(base, **values)


def parse_realism(
    table: Any, source: str = "<memory>", *, base: Realism | None = None, allow_profile: bool = True
) -> Realism:
    """A decoded ``[realism]`` table: ``profile = NAME`` (a shipped name or a path) as the base,
    then each section's fields override it. Errors name the field: ``realism.camera.noise_sigma``."""
    if not isinstance(table, dict):
        raise RealismError(f"{source}: realism: must be a table, got {table!r}")
    table = dict(table)
    realism = base or IDEAL
    if "profile" in table:
        name = table.pop("profile")
        if not allow_profile:
            raise RealismError(
                f"{source}: realism.profile: a profile file cannot name another profile"
            )
        if not isinstance(name, str) or not name:
            raise RealismError(
                f"{source}: realism.profile: must be a profile name or path, got {name!r}"
            )
        realism = load_realism(
            name, relative_to=Path(source).parent if source != "<memory>" else None
        )
    out = {}
    for key, sub in table.items():
        if key not in SECTIONS:
            raise RealismError(
                f"{source}: realism.{key}: unknown field; allowed: profile, {', '.join(SECTIONS)}"
            )
        out[key] = _section(SECTIONS[key], getattr(realism, key), sub, f"{source}: realism.{key}")
    return replace(realism, **out)


def available_profiles() -> list[str]:
    return sorted(p.stem for p in PROFILE_DIR.glob("*.toml"))


@functools.lru_cache(maxsize=1)
def profile_choices() -> str:
    """The shipped profiles' names for a command's help: "daylight, harsh, ideal, webcam" (the
    folder listed once per process, however many parsers ask)."""
    return ", ".join(available_profiles())


def profile_path(name: str, relative_to: Path | None = None) -> Path:
    """A bare name such as 'webcam' means the shipped profile; anything else is a path."""
    if "/" not in name and "\\" not in name and not name.endswith(".toml"):
        return PROFILE_DIR / f"{name}.toml"
    path = Path(name)
    return (
        relative_to / path
        if relative_to is not None and not path.is_absolute() and not path.exists()
        else path
    )


def load_realism(name_or_path: str | Path | Realism, relative_to: Path | None = None) -> Realism:
    """A shipped profile by name ('webcam') or a profile file (TOML with the sections at the top
    level, or under ``[realism]``); a Realism is returned as it is."""
    if isinstance(name_or_path, Realism):
        return name_or_path
    text = str(name_or_path)
    path = profile_path(text, relative_to)
    data = read_toml_file(path, RealismError, "realism profile", ("profiles", available_profiles()))
    data = data.get("realism", data)
    data.pop("description", None)
    label = path.stem if path.parent == PROFILE_DIR else str(path)
    return replace(parse_realism(data, str(path), allow_profile=False), profile=label)
