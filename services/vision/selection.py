"""Selection fields over visual angle: one dynamic neural field per brick colour picks one region.

Each field is an Amari field over the camera's horizontal visual angle (node n at angle
``hfov/2 - (n + 0.5) * resolution``, left positive like Detection.angle):

    tau du/dt  = -u + h + s(x) + c_m m(x) [s(x) = 0] + c_e sum g(x - x') f(u(x')) - c_i sum f(u(x'))
    tau_b dm/dt = f(u(x)) - m(x)  where s(x) > 0,   tau_m dm/dt = -m(x)  elsewhere   (the trace)
    f(u) = 1 / (1 + exp(-beta u)),  g(d) = exp(-d^2 / (2 sigma^2))

``s`` is the colour mask's per-column pixel count of every region vision accepts, binned per node
and saturating at ``saturation_px`` (so two same-coloured bricks give two bumps); ``h < 0`` keeps
a field without input below threshold (a peak needs input to form). Local excitation and global
inhibition let one peak form and suppress every other bump of the colour until one is stronger
by a margin (hysteresis, from the lateral interaction alone). The trace builds (``tau_b``, slower than the competition, so only
the winner gets one) where the peak has input and decays with ``tau_m`` where it has none:
it stands in for the input only where the input is missing, so when the chosen brick is hidden
its peak lives on the trace for ``hold_s`` seconds, then decays.
``tau_m`` is derived from ``hold_s`` (:func:`memory_tau`), so the parameter is the hold time.

Euler steps of at most ``tau / 4`` (the frame interval is cut into equal sub-steps), so the
dynamics is the same at any camera rate. Pure and deterministic: time is the frames' stamps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any, NamedTuple

import msgspec
import numpy as np

from nad.bus_schemas import UNSTAMPED, NeuralField, NeuralFields
from nad.bus_schemas.robot import CONTROL_TICK

if TYPE_CHECKING:
    from nad.bus_schemas import CameraModel
    from nad.services.vision.core import Region

SUBSTEP = 0.25  # the longest Euler step, in units of tau (2 sub-steps a 45 ms frame)
# The resting level rises by this much from the field's left end to its right: two exactly equal
# bricks (a symmetric synthetic frame) would otherwise keep two balanced peaks for ever, where a
# real field's noise breaks the tie. Far below anything a pixel changes (input_gain / 24 px).
TIE_TILT = 1e-3
# the reductions ndarray.any, .max and .all compute, called without their Python wrappers
# (vision's core takes all_of too: ``all_of(a, None)`` is ``a.all()``)
_any, all_of, _max = np.logical_or.reduce, np.logical_and.reduce, np.maximum.reduce


class SelectionConfigError(ValueError):
    """A selection parameter gives a field that cannot select or hold; names the field."""


@dataclass(frozen=True)
class SelectionConfig:
    """The fields' equation parameters (``[selection]`` in default.toml documents each)."""

    enabled: bool = True
    resolution_deg: float = 1.0
    tau_s: float = 0.1
    resting: float = -1.0
    beta: float = 4.0
    excitation: float = 1.0
    excitation_width_deg: float = 2.0
    inhibition: float = 1.0
    input_gain: float = 4.0
    saturation_px: float = 24.0
    memory_gain: float = 3.0
    memory_build_s: float = 0.3
    hold_s: float = 3.0
    track_deg: float = 10.0
    max_gap_s: float = 1.0
    nominal_dt_s: float = CONTROL_TICK  # frames without stamps: one control tick apart


class _SubSteps(NamedTuple):
    """A frame interval's Euler sub-steps: their count, gain h / tau and 1 - gain, beta / 2,
    the lateral matrix times gain, the trace's growth where there is input, what it keeps of
    itself with input, without, and while no single peak stands, and the recall's gain. The
    scalars as 0-d float64 arrays (:func:`_scalar`)."""

    n: int
    gain: np.ndarray
    relax: np.ndarray
    half_beta: np.ndarray
    lateral: np.ndarray
    grow: np.ndarray
    keep_present: np.ndarray
    keep_absent: np.ndarray
    keep_none: np.ndarray
    recall: np.ndarray


def _scalar(x: float) -> np.ndarray:
    """``x`` as a 0-d float64 array: a ufunc takes it as it is, where it converts a Python
    float anew every call (~1.4 k instructions; the same float64, so the same results)."""
    out = np.asarray(x, np.float64)
    out.flags.writeable = False
    return out


_ONE = _scalar(1.0)


class SelectionField:
    """One field's state: activation ``u`` and memory trace ``m`` over ``size`` nodes."""

    def __init__(self, config: SelectionConfig, size: int, tau_m: float) -> None:
        self.config, self.size, self.tau_m = config, size, tau_m
        c = config
        # The lateral interaction as one matrix: the Gaussian kernel (cut at 3 sigma, as a
        # convolution over the field's nodes would be) minus the global inhibition. With
        # f = (1 + tanh(beta u / 2)) / 2, W f = W 1 / 2 + (W / 2) tanh(.): the constant half goes
        # into the drive, so a sub-step is one tanh and one matrix-vector product.
        reach = max(1, math.ceil(3 * c.excitation_width_deg / c.resolution_deg))
        d = np.subtract.outer(np.arange(size), np.arange(size)) * c.resolution_deg
        near = np.abs(d) <= reach * c.resolution_deg
        lateral = (
            np.where(near, c.excitation * np.exp(-0.5 * (d / c.excitation_width_deg) ** 2), 0.0)
            - c.inhibition
        )
        self._half_lateral = 0.5 * lateral
        self._lateral_bias = self._half_lateral.sum(axis=1)
        self._resting = c.resting + TIE_TILT * np.linspace(0.0, 1.0, size)
        self.u = self._resting.copy()
        self.m = np.zeros(size)
        self.input = np.zeros(size)
        self._input_clear = True  # input is all 0 (cleared, not stepped since)
        self._rest = True  # u is exactly the resting level and m is 0
        self._near_rest = self._resting + 1e-6
        self._steps: tuple[float, _SubSteps] | None = None
        self._t, self._more = np.empty(size), np.empty(size)  # a sub-step's scratch buffers
        self._peak: tuple[int | None] | None = None  # peak(), while u is unchanged
        self._input_gain, self._saturation = _scalar(c.input_gain), _scalar(c.saturation_px)

    def reset(self) -> None:
        self.u[:] = self._resting
        self.m[:] = 0.0
        self._rest = True
        self._peak = None

    @property
    def at_rest(self) -> bool:
        return self._rest

    def clear_input(self) -> None:
        """No input this frame, for a field at rest (nothing to step)."""
        if not self._input_clear:  # a colour out of view stays so for many frames
            self.input[:] = 0.0
            self._input_clear = True

    def output(self) -> np.ndarray:
        return 0.5 + 0.5 * np.tanh(0.5 * self.config.beta * self.u)  # the logistic, no overflow

    def step(self, counts: np.ndarray, dt: float) -> None:
        """Advance by ``dt`` seconds with the per-node pixel counts ``counts`` as input."""
        self.input = self._input_gain * np.minimum(_ONE, counts / self._saturation)
        self._input_clear = False
        if dt <= 0 or (self._rest and not _any(counts, None)):
            return  # nothing to do: no time passed, or no input to a field at rest
        self._rest = False
        self._peak = None
        present = counts > 0
        s = self._substeps(dt)
        # the trace's linear relaxations integrated exactly over a sub-step (stable for any tau):
        # m <- keep m + grow (1 + t), building toward f where there is input, decaying elsewhere
        grow = present * s.grow  # halves: f = 1/2 + tanh(.)/2
        keep = np.where(present, s.keep_present, s.keep_absent)
        # u <- (1 - gain) u + gain (drive + recall m + W f); the constant part of the drive
        # (the trace stands in for missing input only) and the matrix scaled by gain once
        drive = s.gain * (self._resting + self.input + self._lateral_bias)
        recall = np.where(present, 0.0, s.recall)
        u, m, t, more = self.u, self.m, self._t, self._more
        for _ in range(s.n):
            np.multiply(u, s.half_beta, t)
            np.tanh(t, t)
            u *= s.relax
            np.multiply(recall, m, more)
            more += drive  # drive + recall m, as one sum: the same rounding
            more += s.lateral @ t
            u += more
            # The trace records a selection once made: it builds only while one peak stands
            # (two bumps rising together must not both be written in before one wins).
            # one stretch above 0: the nodes' flags, those at 0 stripped off both ends, hold
            # no 0 (bytes' own search, without nonzero's array and numpy scalars)
            above = (u > 0).tobytes().strip(b"\0")
            if above and b"\0" not in above:
                m *= keep
                t += _ONE
                t *= grow
                m += t
            else:
                m *= s.keep_none
        if _max(m, None) < 1e-6 and all_of(u < self._near_rest, None):
            self.reset()  # decayed: back to rest exactly, so an idle field costs nothing

    def _substeps(self, dt: float) -> _SubSteps:
        """The sub-steps' constants for a frame interval ``dt``: the same every frame of a
        stream, so made once per interval (the matrix product is most of it)."""
        if self._steps is None or self._steps[0] != dt:
            c = self.config
            n = max(1, math.ceil(dt / (SUBSTEP * c.tau_s)))
            h = dt / n
            build, decay = -math.expm1(-h / c.memory_build_s), -math.expm1(-h / self.tau_m)
            gain = h / c.tau_s
            grow = 0.5 * build
            self._steps = (
                dt,
                _SubSteps(
                    n,
                    _scalar(gain),
                    _scalar(1.0 - gain),
                    _scalar(0.5 * c.beta),
                    gain * self._half_lateral,
                    _scalar(grow),
                    _scalar(1.0 - 2.0 * grow - 0.0),
                    _scalar(1.0 - 0.0 - decay),
                    _scalar(1.0 - decay),
                    _scalar(gain * c.memory_gain),
                ),
            )
        return self._steps[1]

    def peak(self) -> int | None:
        """The node of the peak (the highest activation above 0), None without a peak."""
        if self._peak is None:  # kept until u changes (a step or a reset)
            k = int(self.u.argmax())
            self._peak = (k if self.u[k] > 0 else None,)
        return self._peak[0]


def field_size(config: SelectionConfig, hfov: float) -> int:
    return max(1, math.ceil(math.degrees(hfov) / config.resolution_deg - 1e-9))


def node_of_column(config: SelectionConfig, camera: CameraModel, cols: int) -> np.ndarray:
    """The field node each image column falls in (its centre ray's horizontal angle)."""
    u = np.arange(cols, dtype=float)
    fx = camera.fx if camera.fx > 0 else (cols / 2) / math.tan(camera.hfov / 2)
    phi = np.degrees(np.arctan2(-(u - camera.cx), fx))
    k = np.floor((math.degrees(camera.hfov) / 2 - phi) / config.resolution_deg).astype(np.intp)
    return np.clip(k, 0, field_size(config, camera.hfov) - 1)


def node_angles(config: SelectionConfig, hfov: float) -> tuple[float, float]:
    """(angle of node 0's centre, step between nodes), rad: node n is at first + n * step."""
    res = math.radians(config.resolution_deg)
    return hfov / 2 - res / 2, -res


# ---- derived quantities and checks -------------------------------------------------------------
REFERENCE_WIDTH = 6  # nodes: a brick at ~0.2 m, the reference of the derivations below


def _bump(size: int, centre: int, amplitude: float, width: int = REFERENCE_WIDTH) -> np.ndarray:
    counts = np.zeros(size)
    lo = max(0, centre - width // 2)
    counts[lo : lo + width] = amplitude
    return counts


def hold_time(
    config: SelectionConfig,
    tau_m: float,
    dt: float | None = None,
    seen_s: float = 1.0,
    size: int = 60,
) -> float:
    """Seconds a peak lives on after its input (a reference brick seen for ``seen_s``) vanishes;
    ``inf`` if it outlives 10 x hold_s."""
    dt = config.nominal_dt_s if dt is None else dt
    f = SelectionField(config, size, tau_m)
    bump = _bump(size, size // 2, config.saturation_px)
    for _ in range(round(seen_s / dt)):
        f.step(bump, dt)
    if f.peak() is None:
        return 0.0
    none = np.zeros(size)
    t = 0.0
    while t < 10 * config.hold_s:
        f.step(none, dt)
        t += dt
        if f.peak() is None:
            return t
    return math.inf


@lru_cache(maxsize=32)
def memory_tau(config: SelectionConfig) -> float:
    """The trace's time constant that makes a hidden brick's peak last ``hold_s`` (at the nominal
    frame interval; hold_time is nearly linear in tau_m, so two probes and one secant step).
    Raises SelectionConfigError when the field cannot select one peak or hold one."""
    c = config
    _check_selects(c)
    if math.isinf(hold_time(c, 1e-3)):
        raise SelectionConfigError(
            "field 'selection': a peak outlives its input without any memory (excitation "
            f"{c.excitation} too strong against resting level {c.resting}); allowed: a field "
            "that needs input or its trace to keep a peak"
        )
    lo, hi = 0.25 * c.hold_s, c.hold_s
    t_lo, t_hi = hold_time(c, lo), hold_time(c, hi)
    if not (0 < t_lo < t_hi < math.inf):
        raise SelectionConfigError(
            f"field 'selection.memory_gain' is {c.memory_gain}: the trace does not hold a peak "
            f"(hold {t_lo:.2f} s, {t_hi:.2f} s for tau_m {lo:.2f}, {hi:.2f} s); allowed: a gain "
            "that sustains a peak without input"
        )
    tau = lo
    for _ in range(3):  # secant steps on hold_time(tau) = hold_s
        tau = max(1e-3, lo + (c.hold_s - t_lo) * (hi - lo) / (t_hi - t_lo))
        t = hold_time(c, tau)
        if abs(t - c.hold_s) <= 0.02 * c.hold_s or not math.isfinite(t):
            break
        lo, t_lo, hi, t_hi = hi, t_hi, tau, t
        if t_hi == t_lo:
            break
    return tau


def switch_difference(config: SelectionConfig, size: int = 60) -> float:
    """The input (units of ``input_gain``) by which a rival brick must exceed the chosen one to
    take its peak within 2 s: both the reference width, the chosen at half saturation, one
    peak formed on it first. ``inf`` if no rival up to saturation can."""
    c = config
    a = c.saturation_px / 2
    tau = memory_tau(c)

    def takes_over(b: float) -> bool:
        f = SelectionField(c, size, tau)
        chosen = _bump(size, size // 4, a)
        for counts in (
            chosen + _bump(size, 3 * size // 4, a) * (1 - 1e-3),
            chosen + _bump(size, 3 * size // 4, b),
        ):
            for _ in range(round(2.0 / c.nominal_dt_s)):
                f.step(counts, c.nominal_dt_s)
        k = f.peak()
        return k is not None and k > size // 2

    lo, hi = a, c.saturation_px
    if not takes_over(hi):
        return math.inf
    while hi - lo > 0.01 * a:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if takes_over(mid) else (mid, hi)
    return c.input_gain * (hi - a) / c.saturation_px


def _check_selects(c: SelectionConfig, size: int = 60) -> None:
    """One reference brick must form a peak; two equal ones far apart, exactly one."""
    one = SelectionField(c, size, 1e-3)
    bump = _bump(size, size // 2, c.saturation_px)
    for _ in range(round(1.0 / c.nominal_dt_s)):
        one.step(bump, c.nominal_dt_s)
    if one.peak() is None:
        raise SelectionConfigError(
            f"field 'selection.input_gain' is {c.input_gain}: a brick forms no peak with resting "
            f"level {c.resting}; allowed: input_gain + excitation above -resting"
        )
    width = int(np.count_nonzero(one.u > 0))
    if width > 3 * REFERENCE_WIDTH:
        raise SelectionConfigError(
            f"field 'selection.inhibition' is {c.inhibition}: a brick {REFERENCE_WIDTH} nodes wide "
            f"gives a peak {width} nodes wide; allowed: an inhibition that keeps a peak local"
        )
    two = SelectionField(c, size, 1e-3)
    both = _bump(size, size // 4, c.saturation_px) + _bump(size, 3 * size // 4, c.saturation_px)
    both[size // 4 - REFERENCE_WIDTH // 2 - 1] += 1  # a pixel of asymmetry, as any real pair has
    for _ in range(round(2.0 / c.nominal_dt_s)):
        two.step(both, c.nominal_dt_s)
    peaks = _peak_count(two.u)
    if peaks != 1:
        raise SelectionConfigError(
            f"field 'selection.inhibition' is {c.inhibition}: two equal bricks give {peaks} peaks; "
            "allowed: an inhibition that leaves one"
        )


def _peak_count(u: np.ndarray) -> int:
    """Separate stretches of nodes above threshold."""
    above = u > 0
    return int(above[0]) + int(np.count_nonzero(above[1:] > above[:-1]))


# ---- the fields of vision ----------------------------------------------------------------------
@dataclass
class _Colour:
    field: SelectionField
    last: Region | None = None  # the region the field chose in the last frame it had one
    held: bool = False


Candidate = tuple["Region", np.ndarray]  # a region and its pixel count per image column


class Selection:
    """Per brick colour: a field, and from it the region vision reports (see :meth:`choose`)."""

    def __init__(self, config: SelectionConfig) -> None:
        self.config = config
        self.tau_m = memory_tau(config) if config.enabled else 1.0
        self.colours: dict[str, _Colour] = {}
        self._nodes: tuple[Any, np.ndarray] | None = None
        self._seen: tuple[CameraModel, int] | None = None  # the camera and width of _nodes
        self._size = 0  # the fields' size, with _nodes
        self.hfov = 0.0

    def reset(self) -> None:
        for c in self.colours.values():
            c.field.reset()
            c.last, c.held = None, False

    def _columns(self, camera: CameraModel, cols: int) -> np.ndarray:
        seen = self._seen
        if seen is not None and seen[0] is camera and seen[1] == cols and self._nodes is not None:
            return self._nodes[1]  # the same camera model as last frame (a frozen struct)
        self._seen = (camera, cols)
        key = (camera.fx, camera.cx, camera.hfov, cols)
        if self._nodes is None or self._nodes[0] != key:
            self._nodes = (key, node_of_column(self.config, camera, cols))
            self._size = field_size(self.config, camera.hfov)
            if camera.hfov != self.hfov:
                self.hfov = camera.hfov
                self.colours.clear()  # another field of view: other nodes
        return self._nodes[1]

    def choose(
        self, name: str, candidates: list[Candidate], camera: CameraModel, cols: int, dt: float
    ) -> Region | None:
        """Step ``name``'s field with this frame's regions (largest first) and say which to
        report: the one under the peak, or else the nearest within ``track_deg`` (a turning
        robot sweeps a brick across the view faster than the peak follows); without a peak the
        largest (the field forms its peak within a few frames); with the peak over no region, the
        largest if the colour has one in view, else the last region, held (``held``), while the
        peak outlives the pixels of a brick that vanished inside the view. A brick that left through an image edge (its last
        region touched the left, right or bottom edge) is let go at once: it is out of view,
        not hidden, and motion's dead reckoning knows more about it than a visual angle."""
        nodes = self._columns(camera, cols)
        size = self._size
        state = self.colours.get(name)
        if state is None:
            state = self.colours[name] = _Colour(SelectionField(self.config, size, self.tau_m))
        if not candidates and state.field.at_rest:  # the common case of a colour not in view
            state.field.clear_input()
            state.last, state.held = None, False
            return None
        profiles = [np.bincount(nodes, weights=counts, minlength=size) for _, counts in candidates]
        total: np.ndarray = (
            profiles[0]  # what the sum of one gives
            if len(profiles) == 1
            else (np.sum(profiles, axis=0) if profiles else np.zeros(size))
        )
        f = state.field
        f.step(total, dt)
        state.held = False
        if f.peak() is None:
            chosen = candidates[0][0] if candidates else None
        else:
            best = _under_peak(f, profiles)
            if best >= 0:
                chosen = candidates[best][0]
            elif (near := self._nearest(f.peak(), profiles)) is not None:
                chosen = candidates[near][0]  # the brick moved faster than the peak (a turn)
            elif candidates:
                # the peak holds a hidden brick, another of the colour is in view: that one is
                # reported (a visible brick is never hidden from motion, which steers around it)
                chosen = candidates[0][0]
            elif state.last is not None and not _at_edge(state.last):
                state.held = True
                return msgspec.structs.replace(state.last, held=True)
            else:
                f.reset()  # out of view, or nothing to hold: let the peak go
                chosen = None
        state.last = chosen
        return chosen

    def _nearest(self, peak: int | None, profiles: list[np.ndarray]) -> int | None:
        """The region nearest the peak if within ``track_deg`` of it, else None."""
        best, reach = None, self.config.track_deg / self.config.resolution_deg
        for k, p in enumerate(profiles):
            nodes = p.nonzero()[0]  # p is 1-D: np.flatnonzero's answer
            d = float(np.min(np.abs(nodes - peak))) if peak is not None and nodes.size else math.inf
            if d <= reach:
                best, reach = k, d
        return best

    def message(self, image_stamp: int) -> NeuralFields:
        """The fields as a bus message (values rounded to 0.01: a view, not a replay source;
        the core replays from the frames)."""
        first, step = node_angles(self.config, self.hfov)
        return NeuralFields(
            header=UNSTAMPED,
            image_stamp=image_stamp,
            first_angle=first,
            step=step,
            fields=[
                NeuralField(
                    color=name,
                    activation=np.round(u, 2).tolist(),
                    input=np.round(s, 2).tolist(),
                    peak=-1 if peak is None else peak,
                    held=held,
                )
                for name, u, s, peak, held in self.snapshot()
            ],
        )

    def snapshot(self) -> list[tuple[str, np.ndarray, np.ndarray, int | None, bool]]:
        """(colour, activation, input, peak node, held) of every field, in creation order."""
        return [
            (n, c.field.u, c.field.input, c.field.peak(), c.held) for n, c in self.colours.items()
        ]


def _under_peak(field: SelectionField, profiles: list[np.ndarray]) -> int:
    """The region whose profile the field's output above 0 weighs most (the first of the
    highest), -1 when none has a pixel under it."""
    if len(profiles) == 1:  # weights above 0 are >= 1/2 and pixels >= 1: any overlap scores > 0
        return 0 if _any(np.logical_and(field.u > 0, profiles[0] > 0), None) else -1
    weight = np.where(field.u > 0, field.output(), 0.0)
    scores = [float(weight @ p) for p in profiles]
    # the first of the highest, as np.argmax gives it (on plain floats)
    best = max(range(len(scores)), key=scores.__getitem__) if scores else -1
    return best if best >= 0 and scores[best] > 0 else -1


def _at_edge(region: Region) -> bool:
    left, _, width, _ = region.bbox
    return left <= 0 or left + width >= region.cols or region.at_bottom
