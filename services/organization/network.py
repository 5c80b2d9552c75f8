"""Network files (TOML) -> validated coupling matrices, stimulus rules, bindings and goals.

File layout (every table and field is checked; unknown ones are errors):

    [network]        name, description
    [parameters]     tau, dt, h, c_mot, beta, noise, seed
    [goal_stimulus]  amplitude, duration (steps)
    [dissatisfaction]  patience (steps a motor neuron may stay on), retries (regenerations)
    [[neuron]]       number, label, category, self, and, or, inhibited_by, goal_source, patience,
                     description
    [[stimulus]]     neuron, when | when_any, amplitude, otherwise          (see stimuli.py)
    [[binding]]      neuron, set, value          (motor neuron sets an internal variable)
    [parameter.<kind>]  <value> = "<intention label>"   (goal parameter values -> sources)
    [goal.<name>]    intention, params, description

Couplings are written at the receiver, by label: ``and = { armUp = 0.15 }`` puts 0.15 in
A[self, armUp]; ``or`` fills H, ``inhibited_by`` fills gamma (positive, subtracted), ``self`` is
A_ii and ``goal_source`` is M_ii (makes the neuron a source of motivation).
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import msgspec
import numpy as np

from nad.services.organization.dynamics import (
    MAX_DT_OVER_TAU,
    SPARSE_THRESHOLD,
    DynamicsParams,
    Wiring,
)
from nad.services.organization.stimuli import FIELDS, PredicateError, StimulusRule, parse_condition
from nad.services.organization.stimulus_code import StimulusMap
from nad.services.runtime.config_file import ProblemError, decode, one_of

CATEGORIES = ("perceptual", "motor", "success", "inter", "intention", "default")
VARIABLES = FIELDS["internal"]
T = TypeVar("T")
Edges = dict[tuple[int, int], float]  # (receiver i, sender j) -> weight, non-zero only

if TYPE_CHECKING:
    import scipy.sparse as sp


class NetworkError(ValueError):
    """A network file breaks a rule. ``rule`` names it; the message names file, neuron, field."""

    def __init__(
        self,
        path: str,
        rule: str,
        detail: str,
        *,
        neuron: str | None = None,
        field: str | None = None,
    ):
        self.path, self.rule, self.neuron, self.field = path, rule, neuron, field
        where = "".join(
            [f", neuron {neuron!r}" if neuron else "", f", field {field!r}" if field else ""]
        )
        super().__init__(f"{path}{where}: [{rule}] {detail}")


_BASE = DynamicsParams()
if TYPE_CHECKING:  # a Literal built at run time: to the type checker, the str it holds
    Category = str
    Variable = str
else:
    Category = one_of(CATEGORIES)
    Variable = one_of(VARIABLES)


# The file's shape. Types, required fields and unknown fields are msgspec's; the named rules
# (signs, references, graph structure) are checked by _Compiler.
class _Table(msgspec.Struct, forbid_unknown_fields=True):
    pass


class _Meta(_Table):
    name: str | None = None
    description: str = ""


class _Parameters(_Table):
    tau: float = _BASE.tau
    dt: float = _BASE.dt
    h: float = _BASE.h
    c_mot: float = _BASE.c_mot
    beta: float = _BASE.beta
    noise: float = _BASE.noise
    seed: int | None = _BASE.seed


class _GoalStimulus(_Table):
    amplitude: float = 0.75
    duration: int = 5


class _Dissatisfaction(_Table):
    patience: int = 0
    retries: int = 0


class _Neuron(_Table):
    number: int
    label: Annotated[str, msgspec.Meta(min_length=1)]
    category: Category
    self_: float = msgspec.field(default=0.0, name="self")
    and_: dict[str, float] = msgspec.field(default_factory=dict, name="and")
    or_: dict[str, float] = msgspec.field(default_factory=dict, name="or")
    inhibited_by: dict[str, float] = {}
    goal_source: float = 0.0
    patience: int | None = None
    description: str = ""


_Texts = str | Annotated[list[str], msgspec.Meta(min_length=1)] | None


class _Stimulus(_Table):
    neuron: str
    amplitude: float
    when: _Texts = None
    when_any: _Texts = None
    otherwise: float = 0.0


class _Binding(_Table):
    neuron: str
    set: Variable
    value: Annotated[str, msgspec.Meta(min_length=1)]


class _Goal(_Table):
    intention: str | None = None
    params: list[str] = []
    description: str = ""


class _File(_Table):
    network: _Meta = msgspec.field(default_factory=_Meta)
    parameters: _Parameters = msgspec.field(default_factory=_Parameters)
    goal_stimulus: _GoalStimulus = msgspec.field(default_factory=_GoalStimulus)
    dissatisfaction: _Dissatisfaction = msgspec.field(default_factory=_Dissatisfaction)
    neuron: list[_Neuron] = []
    stimulus: list[_Stimulus] = []
    binding: list[_Binding] = []
    parameter: dict[str, Any] = {}  # checked by parameter_values(), which names the kind
    goal: dict[str, Any] = {}  # each goal decoded alone, so that errors can name it


# A refused value of these fields breaks a rule of its own, not just a type.
_RULE_OF_FIELD = {"category": "unknown-category", "set": "unknown-variable"}


def _decode(path: str, data: Any, type_: type[T], where: tuple[str, ...] = ()) -> T:
    """``data`` as ``type_``; a refused field raises a NetworkError naming table, neuron and field."""
    try:
        return decode(data, type_)
    except ProblemError as err:
        p = err.problem
    steps = (*where, *p.path)
    neuron = None
    if (
        len(p.path) > 1
        and isinstance(p.path[1], int)
        and p.path[0] in ("neuron", "stimulus", "binding")
    ):
        entry = data[p.path[0]][p.path[1]]
        ref = (
            entry.get("label" if p.path[0] == "neuron" else "neuron")
            if isinstance(entry, dict)
            else None
        )
        neuron = f"#{p.path[1]}" if ref is None else str(ref)
    key = str(steps[-1]) if steps and isinstance(steps[-1], str) else None
    if p.kind == "unknown":
        tables = [s for s in steps[:-1] if isinstance(s, str)]
        table = (
            f"[[{tables[0]}]]"
            if len(steps) > 2 and isinstance(steps[1], int)
            else f"[{'.'.join(tables)}]"
            if tables
            else "the file"
        )
        raise NetworkError(
            path,
            "unknown-field",
            f"unknown field {key!r} in {table}; allowed: {p.allowed}",
            neuron=neuron,
            field=key,
        ) from None
    name = ".".join(s for s in steps if isinstance(s, str)) or "the file"
    got = "missing" if p.kind == "missing" else f"{p.value!r}"
    raise NetworkError(
        path,
        _RULE_OF_FIELD.get(key or "", "wrong-type"),
        f"{name} is {got}; allowed: {p.allowed}",
        neuron=neuron,
        field=key,
    ) from None


@dataclass(frozen=True)
class VariableBinding:
    """A neuron that sets an internal variable (e.g. the target colour) to a value while it is on."""

    neuron: int
    variable: str
    value: str


@dataclass(frozen=True)
class GoalDef:
    """A goal the network offers: its intention neuron and the parameters it takes."""

    name: str
    intention: int | None
    params: tuple[str, ...]
    description: str = ""


@dataclass(frozen=True)
class Dissatisfaction:
    """A motor neuron on for more than its patience (steps) without its success switching it
    off makes no progress: the sequence is regenerated from the current context, at most
    ``retries`` times per goal, and then the goal fails. Patience 0 means never."""

    patience: tuple[int, ...] = ()  # per neuron (0 for non-motor neurons)
    retries: int = 0


@dataclass(frozen=True)
class Couplings:
    """The coupling matrices of ``n`` neurons as their non-zero entries: A (its diagonal the
    self-excitation), H and gamma. Scipy's sparse matrices are made from them only when asked
    for: a small network's dynamics runs on dense arrays and never imports scipy."""

    n: int
    a: Edges
    h: Edges
    g: Edges
    _csr: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    _wiring: Wiring | None = field(default=None, compare=False, repr=False)

    def dense(self, name: str) -> np.ndarray:
        """Matrix ``name`` ("a", "h" or "g") as an n x n float array."""
        out = np.zeros((self.n, self.n))
        edges: Edges = getattr(self, name)
        if edges:
            rows, cols = zip(*edges, strict=True)
            out[rows, cols] = list(edges.values())
        return out

    def csr(self, name: str) -> sp.csr_matrix:
        """Matrix ``name`` as scipy CSR (made once)."""
        if name not in self._csr:
            import scipy.sparse as sp  # only here: see the class

            edges: Edges = getattr(self, name)
            rows = [i for i, _ in edges]
            cols = [j for _, j in edges]
            self._csr[name] = sp.csr_matrix(
                (np.array(list(edges.values()), float), (rows, cols)), shape=(self.n, self.n)
            )
        return self._csr[name]

    def for_dynamics(self) -> tuple[Any, Any, Any]:
        """(A, H, gamma) as the dynamics takes them: dense up to SPARSE_THRESHOLD neurons."""
        if self.n > SPARSE_THRESHOLD:
            return self.csr("a"), self.csr("h"), self.csr("g")
        return self.dense("a"), self.dense("h"), self.dense("g")

    def wiring(self) -> Wiring:
        """The dynamics' wiring of these couplings, made once: a network loaded once per
        process (load_network) gives every run's Dynamics the same read-only wiring."""
        wiring = self._wiring
        if wiring is None:
            wiring = Wiring.of(*self.for_dynamics())
            object.__setattr__(self, "_wiring", wiring)  # a cache, as _csr (compare=False)
        return wiring


@dataclass
class Network:
    """A network file loaded and checked: labels, categories, the coupling matrices, stimuli,
    bindings and goals."""

    path: str
    name: str
    sha256: str
    labels: list[str]
    categories: list[str]
    couplings: Couplings
    M: np.ndarray
    params: DynamicsParams
    goal_amplitude: float
    goal_duration: int
    stimuli: list[StimulusRule]
    bindings: list[VariableBinding]
    goals: dict[str, GoalDef]
    parameter_values: dict[str, dict[str, int]]
    description: str = ""
    dissatisfaction: Dissatisfaction = field(default_factory=Dissatisfaction)
    index: dict[str, int] = field(default_factory=dict)
    # the stimulus rules as one function (stimulus_code.py), made once per network
    stimulus_map: StimulusMap = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.index = {label: i for i, label in enumerate(self.labels)}
        self.stimulus_map = StimulusMap(self.stimuli, self.n, self.labels, self.path)

    @property
    def n(self) -> int:
        return len(self.labels)

    @property
    def A(self) -> sp.csr_matrix:
        return self.couplings.csr("a")

    @property
    def H(self) -> sp.csr_matrix:
        return self.couplings.csr("h")

    @property
    def gamma(self) -> sp.csr_matrix:
        return self.couplings.csr("g")

    def of_category(self, category: str) -> list[int]:
        return [i for i, c in enumerate(self.categories) if c == category]


def load_network(path: str | Path) -> Network:
    """Read, parse and compile a network file; every failure is a NetworkError naming the file.

    The file is read every time; the same path with the same contents gives the network
    compiled before (read-only: nothing changes a Network once built). An evaluation worker
    loads one network for every run, with a command line that differs by the goal's
    parameters, and parsing the TOML is most of a run's set-up."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise NetworkError(str(path), "unreadable", str(err)) from None
    key = (str(path), raw)
    if key not in _COMPILED:
        try:
            data = tomllib.loads(raw.decode("utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
            raise NetworkError(str(path), "toml-syntax", str(err)) from None
        network = compile_network(data, path=str(path), sha256=hashlib.sha256(raw).hexdigest())
        if len(_COMPILED) >= NETWORKS_KEPT:
            _COMPILED.clear()
        _COMPILED[key] = network
    return _COMPILED[key]


NETWORKS_KEPT = 8
_COMPILED: dict[tuple[str, bytes], Network] = {}  # (path, contents) -> the network compiled


def compile_network(data: dict, *, path: str = "<memory>", sha256: str = "") -> Network:
    return _Compiler(data, path).build(sha256)


class _Compiler:
    def __init__(self, data: dict, path: str):
        self.file = _decode(path, data, _File)
        self.path = path

    def fail(self, rule: str, detail: str, **kw) -> NetworkError:
        return NetworkError(self.path, rule, detail, **kw)

    # -- sections ------------------------------------------------------------------------
    def build(self, sha256: str) -> Network:
        meta = self.file.network
        params = self.parameters()
        amplitude, duration = self.file.goal_stimulus.amplitude, self.file.goal_stimulus.duration
        if amplitude <= -params.h or duration < 1:
            raise self.fail(
                "goal-stimulus",
                f"goal_stimulus needs amplitude > |h| = {-params.h} and "
                f"duration >= 1 step (got {amplitude}, {duration})",
            )
        labels, categories, neurons = self.neurons()
        index = {label: i for i, label in enumerate(labels)}
        couplings, M = self.couplings(neurons, index)
        self.validate(labels, categories, couplings, M)
        stimuli = self.stimuli(index)
        bindings = self.bindings(index, categories)
        values = self.parameter_values(index, categories, M)
        goals = self.goals(index, categories, M, values)
        dissatisfaction = self.dissatisfaction(neurons, categories)
        return Network(
            path=self.path,
            name=meta.name if meta.name is not None else Path(self.path).stem,
            sha256=sha256,
            labels=labels,
            categories=categories,
            couplings=couplings,
            M=M,
            params=params,
            goal_amplitude=amplitude,
            goal_duration=duration,
            stimuli=stimuli,
            bindings=bindings,
            goals=goals,
            parameter_values=values,
            description=meta.description,
            dissatisfaction=dissatisfaction,
        )

    def dissatisfaction(self, neurons: list[_Neuron], categories: list[str]) -> Dissatisfaction:
        default, retries = self.file.dissatisfaction.patience, self.file.dissatisfaction.retries
        if default < 0 or retries < 0:
            raise self.fail(
                "dissatisfaction", f"patience and retries must be >= 0 (got {default}, {retries})"
            )
        patience = []
        for entry, cat in zip(neurons, categories, strict=True):
            value = default if entry.patience is None else entry.patience
            if value < 0:
                raise self.fail(
                    "dissatisfaction", f"patience {value} < 0", neuron=entry.label, field="patience"
                )
            if entry.patience is not None and cat != "motor":
                raise self.fail(
                    "dissatisfaction",
                    "patience applies to motor neurons only",
                    neuron=entry.label,
                    field="patience",
                )
            patience.append(value if cat == "motor" else 0)
        return Dissatisfaction(tuple(patience), retries)

    def parameters(self) -> DynamicsParams:
        params = DynamicsParams(**msgspec.structs.asdict(self.file.parameters))
        if params.dt / params.tau > MAX_DT_OVER_TAU:
            raise self.fail(
                "dt-over-tau",
                f"dt/tau = {params.dt / params.tau:g} must be <= {MAX_DT_OVER_TAU}",
                field="dt",
            )
        try:
            params.check()
        except ValueError as err:
            raise self.fail("parameters", str(err)) from None
        return params

    def neurons(self) -> tuple[list[str], list[str], list[_Neuron]]:
        if not self.file.neuron:
            raise self.fail("no-neurons", "the file needs a non-empty [[neuron]] array")
        by_number: dict[int, _Neuron] = {}
        seen: dict[str, int] = {}
        for entry in self.file.neuron:
            name, num = entry.label, entry.number
            if name in seen:
                raise self.fail(
                    "duplicate-label",
                    f"label {name!r} is used by numbers {seen[name]} and {num}",
                    neuron=name,
                    field="label",
                )
            if num in by_number:
                raise self.fail(
                    "duplicate-number",
                    f"number {num} is used by {by_number[num].label!r} and {name!r}",
                    neuron=name,
                    field="number",
                )
            seen[name] = num
            by_number[num] = entry
        n = len(by_number)
        missing = sorted(set(range(n)) - set(by_number))
        if missing:
            extra = sorted(k for k in by_number if k >= n or k < 0)
            raise self.fail(
                "numbering",
                f"numbers must be 0..{n - 1} without gaps; missing {missing}, out of range {extra}",
            )
        ordered = [by_number[i] for i in range(n)]
        return [e.label for e in ordered], [e.category for e in ordered], ordered

    def couplings(self, neurons: list[_Neuron], index: dict[str, int]):
        n = len(neurons)
        A: Edges = {}
        H: Edges = {}
        G: Edges = {}
        M = np.zeros(n)
        for i, entry in enumerate(neurons):
            name, a_self = entry.label, entry.self_
            if a_self < 0:
                raise self.fail(
                    "negative-A",
                    f"self-excitation {a_self} < 0 (A must be >= 0)",
                    neuron=name,
                    field="self",
                )
            if a_self:
                A[i, i] = a_self
            M[i] = entry.goal_source
            if M[i] < 0:
                raise self.fail(
                    "negative-M", f"goal_source {M[i]} < 0", neuron=name, field="goal_source"
                )
            for key, table, mat, rule in (
                ("and", entry.and_, A, "negative-A"),
                ("or", entry.or_, H, "negative-H"),
                ("inhibited_by", entry.inhibited_by, G, "negative-gamma"),
            ):
                for src, w in table.items():
                    if src not in index:
                        raise self.fail(
                            "unknown-label",
                            f"{key} refers to unknown neuron {src!r}",
                            neuron=name,
                            field=key,
                        )
                    j = index[src]
                    if j == i:
                        rule_self = (
                            "self-inhibition" if key == "inhibited_by" else "self-in-coupling"
                        )
                        hint = (
                            "no self-inhibition (gamma_ii = 0)"
                            if key == "inhibited_by"
                            else "write self-excitation as 'self'"
                        )
                        raise self.fail(
                            rule_self,
                            f"{key} names the neuron itself: {hint}",
                            neuron=name,
                            field=key,
                        )
                    if w <= 0:
                        what = (
                            "inhibition is stored positive and subtracted"
                            if key == "inhibited_by"
                            else "weights must be > 0 (inhibition belongs in inhibited_by)"
                        )
                        raise self.fail(rule, f"{key}.{src} = {w}: {what}", neuron=name, field=key)
                    mat[i, j] = w
        return Couplings(n, A, H, G), M

    # -- structural rules ----------------------------------------------------------------------
    def validate(self, labels, categories, couplings: Couplings, M) -> None:
        A, H, G = couplings.a, couplings.h, couplings.g
        conflict = sorted(key for key in G if key in A or key in H)
        if conflict:
            i, j = conflict[0]
            raise self.fail(
                "excite-and-inhibit",
                f"{labels[j]!r} both excites and inhibits it ((A+H) * gamma must be 0)",
                neuron=labels[i],
                field="inhibited_by",
            )
        # who each neuron excites (A u H without the diagonal), ascending: the keys in order
        excites: list[list[int]] = [[] for _ in labels]
        for i, j in sorted({*A, *H}):
            if i != j:
                excites[j].append(i)
        cycle = _find_cycle(excites)
        if cycle:
            names = " -> ".join(labels[k] for k in cycle)
            raise self.fail(
                "cycle",
                f"directed cycle in the excitatory graph (A u H without the "
                f"diagonal): {names}; motivation would never die",
                neuron=labels[cycle[0]],
            )
        for i in np.flatnonzero(M > 0).tolist():
            if excites[i]:
                raise self.fail(
                    "source-feeds-downstream",
                    f"goal source excites {labels[excites[i][0]]!r}; "
                    "a source must not feed anything or it can never be switched off",
                    neuron=labels[i],
                    field="goal_source",
                )
        inhibitors: list[list[int]] = [[] for _ in labels]
        for i, j in G:
            inhibitors[i].append(j)
        for i in range(len(labels)):
            if categories[i] != "motor":
                continue
            if not any(categories[j] == "success" for j in inhibitors[i]):
                raise self.fail(
                    "motor-without-success",
                    "no success neuron inhibits this motor neuron, so nothing would ever stop it",
                    neuron=labels[i],
                    field="inhibited_by",
                )

    # -- stimuli, bindings, goals ----------------------------------------------------------------
    def known_neuron(self, ref: str, index: dict[str, int], table: str) -> None:
        """A ``[[stimulus]]`` or ``[[binding]]`` entry's ``neuron`` must name a neuron."""
        if ref not in index:
            raise self.fail(
                "unknown-label", f"{table} for unknown neuron {ref!r}", neuron=ref, field="neuron"
            )

    def stimuli(self, index: dict[str, int]) -> list[StimulusRule]:
        rules = []
        for entry in self.file.stimulus:
            ref = entry.neuron
            self.known_neuron(ref, index, "stimulus")
            if entry.when is not None and entry.when_any is None:
                key, given = "when", entry.when
            elif entry.when_any is not None and entry.when is None:
                key, given = "when_any", entry.when_any
            else:
                raise self.fail(
                    "stimulus-condition",
                    "give exactly one of 'when' (all hold) or 'when_any' (one holds)",
                    neuron=ref,
                    field="when",
                )
            if not (math.isfinite(entry.amplitude) and math.isfinite(entry.otherwise)):
                raise self.fail(
                    "stimulus-amplitude",
                    f"amplitude and otherwise must be finite numbers, got {entry.amplitude} "
                    f"and {entry.otherwise}",
                    neuron=ref,
                    field="amplitude",
                )
            texts = [given] if isinstance(given, str) else given
            try:
                conditions = [parse_condition(t) for t in texts]
            except PredicateError as err:
                raise self.fail("stimulus-predicate", str(err), neuron=ref, field=key) from None
            rules.append(
                StimulusRule(
                    neuron=index[ref],
                    conditions=conditions,
                    require_all=key == "when",
                    amplitude=entry.amplitude,
                    otherwise=entry.otherwise,
                )
            )
        return rules

    def bindings(self, index, categories) -> list[VariableBinding]:
        out = []
        for entry in self.file.binding:
            ref = entry.neuron
            self.known_neuron(ref, index, "binding")
            if categories[index[ref]] != "motor":
                raise self.fail(
                    "binding-not-motor",
                    "only motor neurons set internal variables",
                    neuron=ref,
                    field="neuron",
                )
            out.append(VariableBinding(index[ref], entry.set, entry.value))
        return out

    def source_label(self, label, index, categories, M, where: str, fld: str) -> int:
        if label not in index:
            raise self.fail(
                "unknown-label", f"{where} refers to unknown neuron {label!r}", field=fld
            )
        i = index[label]
        if categories[i] != "intention" or M[i] <= 0:
            raise self.fail(
                "not-a-source",
                f"{where}: {label!r} must be an intention neuron with goal_source > 0",
                neuron=label,
                field=fld,
            )
        return i

    def parameter_values(self, index, categories, M) -> dict[str, dict[str, int]]:
        out: dict[str, dict[str, int]] = {}
        for kind, values in self.file.parameter.items():
            if not isinstance(values, dict) or not values:
                raise self.fail(
                    "wrong-type",
                    f"[parameter.{kind}] must map values to intention labels",
                    field=kind,
                )
            out[kind] = {
                str(v): self.source_label(lbl, index, categories, M, f"parameter.{kind}.{v}", v)
                for v, lbl in values.items()
            }
        return out

    def goals(self, index, categories, M, values) -> dict[str, GoalDef]:
        out = {}
        for name, raw in self.file.goal.items():
            entry = _decode(self.path, raw, _Goal, ("goal", name))
            intention, params = entry.intention, entry.params
            i = (
                None
                if intention is None
                else self.source_label(
                    intention, index, categories, M, f"goal.{name}.intention", "intention"
                )
            )
            if any(p not in values for p in params):
                raise self.fail(
                    "unknown-parameter",
                    f"goal.{name}.params = {params!r}; parameter kinds: "
                    f"{', '.join(values) or '(none)'}",
                    field="params",
                )
            if i is None and not params:
                raise self.fail(
                    "empty-goal", f"goal {name!r} has neither an intention nor parameters"
                )
            out[name] = GoalDef(name, i, tuple(params), entry.description)
        return out


def _find_cycle(excites: list[list[int]]) -> list[int] | None:
    """A directed cycle j -> i (j excites i; ``excites[j]`` lists those i) as a list of nodes
    ending where it starts, or None."""
    n = len(excites)
    state = np.zeros(n, dtype=np.int8)  # 0 new, 1 on stack, 2 done
    for root in range(n):
        if state[root]:
            continue
        stack = [(root, iter(excites[root]))]
        path = [root]
        state[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                path.pop()
                continue
            if state[nxt] == 1:
                return path[path.index(nxt) :] + [nxt]
            if state[nxt] == 0:
                state[nxt] = 1
                path.append(nxt)
                stack.append((nxt, iter(excites[nxt])))
    return None


def is_large(net: Network) -> bool:
    return net.n > SPARSE_THRESHOLD
