"""The organization core: network + goals + stimuli, one deterministic step per bus tick.

No bus and no I/O: the node feeds the latest messages to ``step()`` and publishes the result.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nad.bus_schemas import (
    UNSTAMPED,
    Detections,
    GoalReply,
    GoalRequest,
    GoalStatus,
    GripperState,
    MotionState,
    Proximity,
)
from nad.bus_schemas.organization import GoalState
from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization.dynamics import Dynamics, DynamicsParams
from nad.services.organization.goals import GoalBook, GoalError, ResolvedGoal
from nad.services.organization.network import Network, load_network
from nad.services.organization.packed import Chosen
from nad.services.organization.stimuli import Inputs

# Goal resets put these back to rest; perceptual neurons keep following the sensors.
MEMORY_CATEGORIES = ("default", "motor", "success", "inter", "intention")


class _Reading:
    """Which neurons are on (u > 0) after a step, and what follows from it: the motor neurons
    on (with their u, read as floats), the patient neurons' flags, the bindings that apply.

    Per step this is one numpy comparison and its bytes compared with the last step's; only
    when some neuron switched (66 of 566 steps of a deliver run) are the lists made again. A
    Python loop over the 28 motor neurons' values cost ~10 k instructions a step."""

    def __init__(
        self,
        u: np.ndarray,
        motors: list[int],
        patient: list[int],
        bindings: list[tuple[int, str, str]],
        labels: list[str],
    ):
        self._flags = np.empty(u.size, dtype=bool)
        self._compare = functools.partial(np.greater, u, np.array(0.0), self._flags)
        self._motors = [(i, labels[i]) for i in motors]
        self._patient, self._bindings, self._n = patient, bindings, u.size
        self._readers: dict[tuple[int, ...], Callable[[Any], tuple[float, ...]]] = {}
        self.flags = b""  # per neuron 1 if on, else 0 (b"": not read yet)
        self.patient_ons: tuple[int, ...] = ()
        self.bound: list[tuple[str, str]] = []  # (variable, value) of the bindings on
        self.active: list[tuple[int, str]] = []  # (neuron, label) of the motor neurons on
        self.read_active: Callable[[Any], tuple[float, ...]] = tuple

    def update(self) -> None:
        self._compare()
        flags = self._flags.tobytes()
        if flags != self.flags:
            self._switched(flags)

    def _switched(self, flags: bytes) -> None:
        self.flags = flags
        self.patient_ons = tuple(flags[i] for i in self._patient)
        self.bound = [(var, value) for i, var, value in self._bindings if flags[i]]
        self.active = [(i, label) for i, label in self._motors if flags[i]]
        on = tuple(i for i, _ in self.active)
        if on not in self._readers:
            if len(self._readers) >= 256:  # a bound on what a long run keeps
                self._readers.clear()
            self._readers[on] = Chosen(list(on), self._n).read
        self.read_active = self._readers[on]


@dataclass
class StepResult:
    """The outcome of one organization step: activations, active motor neurons, bound colours and
    goal events."""

    step: int
    u: np.ndarray
    m: np.ndarray
    active: list[tuple[int, str, float]]  # motor neurons with u > 0
    target_color: str | None
    ground_color: str | None
    events: list[GoalStatus] = field(default_factory=list)


class OrganizationCore:
    """The behavioral organization without I/O: the neural dynamics of a network driven by sensor
    inputs, goals set and tracked, one deterministic step at a time."""

    def __init__(self, network: Network, seed: int | None = None):
        self.net = network
        params = network.params
        if seed is not None:
            params = DynamicsParams(**{**params.__dict__, "seed": seed})
        self.dyn = Dynamics.wired(network.couplings.wiring(), network.M, params)
        self.goals = GoalBook(network)
        self.stimuli = network.stimulus_map
        self.inputs = Inputs()
        self.step_count = 0
        self.goal: ResolvedGoal | None = None
        self._pending: tuple[str, ResolvedGoal | None] | None = None
        self._pulse_left = 0
        self._reached = False
        cats = np.array(network.categories)
        self._memory = np.isin(cats, MEMORY_CATEGORIES)
        motors = np.flatnonzero(cats == "motor").tolist()
        # Conditions of dissatisfaction: the patient neurons (patience > 0) and their patience
        patience = network.dissatisfaction.patience or [0] * network.n
        self._patient = [i for i, p in enumerate(patience) if p > 0]
        self._patience = [patience[i] for i in self._patient]
        bindings = [(b.neuron, b.variable, b.value) for b in network.bindings]
        self._reading = _Reading(self.dyn.u, motors, self._patient, bindings, network.labels)
        self._sources: list[int] = []  # the goal's sources
        self._on_clock()
        self._s_mot_set = False  # a goal pulse is in s_mot
        self._retries_left = 0

    @classmethod
    def from_file(
        cls, path: str | Path = DEFAULT_NETWORK, seed: int | None = None
    ) -> OrganizationCore:
        return cls(load_network(path), seed=seed)

    # -- identity ------------------------------------------------------------------------
    @property
    def labels(self) -> list[str]:
        return self.net.labels

    @property
    def network_hash(self) -> str:
        return self.net.sha256

    def goal_names(self) -> list[str]:
        return self.goals.names()

    # -- goals -----------------------------------------------------------------------------
    @property
    def pending(self) -> bool:
        """An accepted request waits for the next step (a later one would replace it)."""
        return self._pending is not None

    def request(self, req: GoalRequest) -> GoalReply:
        """Validate a goal request; an accepted one takes effect at the next step()."""
        if req.action == "cancel":
            self._pending = ("cancel", None)
            current = self.goal.name if self.goal else ""
            return GoalReply(
                accepted=True, message=f"cancel {current or '(no goal)'}", goal=current
            )
        try:
            goal = self.goals.resolve(req.goal, dict(req.params))
        except GoalError as err:
            return GoalReply(
                accepted=False, message=str(err), goal=req.goal, params=dict(req.params)
            )
        self._pending = ("set", goal)
        labels = ", ".join(f"{i} {self.net.labels[i]}" for i in goal.sources)
        return GoalReply(
            accepted=True,
            message=f"{goal.name}: sources {labels}",
            goal=goal.name,
            params=goal.params,
            sources=list(goal.sources),
        )

    def _event(self, goal: ResolvedGoal, state: GoalState, reason: str = "") -> GoalStatus:
        return GoalStatus(
            header=UNSTAMPED,
            goal=goal.name,
            params=dict(goal.params),
            state=state,
            step=self.step_count,
            sources=list(goal.sources),
            reason=reason,
        )

    def _apply_pending(self, events: list[GoalStatus]) -> None:
        if self._pending is None:
            return
        action, goal = self._pending
        self._pending = None
        if self.goal is not None and (not self._reached or action == "cancel"):
            events.append(
                self._event(self.goal, "cancelled", "after it was reached" if self._reached else "")
            )
        elif action == "cancel":
            # reported even with no goal, so the recording (and a watcher) holds every request
            events.append(
                GoalStatus(
                    header=UNSTAMPED,
                    goal="",
                    params={},
                    state="cancelled",
                    step=self.step_count,
                    sources=[],
                    reason="no goal was set",
                )
            )
        self._restart(goal)
        self._retries_left = self.net.dissatisfaction.retries
        if goal is not None:
            events.append(self._event(goal, "active"))

    def _restart(self, goal: ResolvedGoal | None) -> None:
        """Clear the behavioral memory and every motivation, then pulse ``goal`` (if any):
        latched success / intention neurons would otherwise block the regenerated sequence."""
        self.dyn.reset(self._memory)
        self.dyn.m[:] = self.dyn.params.h
        self.inputs.target_color = None
        self.inputs.ground_color = None
        self.goal, self._reached = goal, False
        self._pulse_left = self.net.goal_duration if goal else 0
        self._sources = list(goal.sources) if goal else []
        self._on_clock()

    def _on_clock(self) -> None:
        """Every patient neuron off, at pursuit step 0 (a goal set, regenerated or ended)."""
        self._t = 0  # steps the goal has been pursued
        self._was_on = (0,) * len(self._patient)
        self._since: list[int | None] = [None] * len(self._patient)  # step it came on, if on
        self._due = math.inf  # the first step at which an on neuron outlasts its patience

    def _count_on(self, ons: tuple[int, ...]) -> None:
        """Each patient neuron's steps on without a break (``_t - since + 1``), counted while
        a goal is pursued (only then are they read, and setting a goal starts them at 0): a
        step with no neuron switched on or off only counts ``_t``. ``ons``: 1 if on, else 0."""
        self._t = t = self._t + 1
        if ons == self._was_on:
            return
        since = self._since
        for j, (on, was) in enumerate(zip(ons, self._was_on, strict=True)):
            if on != was:
                since[j] = t if on else None
        self._was_on = ons
        # on for more than its patience p: t - since + 1 > p, i.e. from step since + p on
        self._due = min(
            (s + p for s, p in zip(since, self._patience, strict=True) if s is not None),
            default=math.inf,
        )

    def _check_progress(self, events: list[GoalStatus]) -> bool:
        """A motor neuron on longer than its patience makes no progress: regenerate the
        sequence from the current context, or, with no retries left, fail the goal (and rest).
        True if the neurons were put back to rest."""
        if self.goal is None or self._reached or self._t < self._due:
            return False
        t = self._t
        stuck = [
            j
            for j, (s, p) in enumerate(zip(self._since, self._patience, strict=True))
            if s is not None and t - s + 1 > p
        ]
        if not stuck:
            return False
        names = ", ".join(self.net.labels[self._patient[j]] for j in stuck)
        steps = max(self._patience[j] for j in stuck)
        goal = self.goal
        if self._retries_left > 0:
            self._retries_left -= 1
            events.append(
                self._event(
                    goal,
                    "regenerated",
                    f"{names} made no progress for {steps} steps; sequence regenerated",
                )
            )
            self._restart(goal)
            return True
        retries = self.net.dissatisfaction.retries
        events.append(
            self._event(
                goal,
                "failed",
                f"{names} made no progress for {steps} steps, after {retries} regeneration(s)",
            )
        )
        self._restart(None)
        return True

    # -- one tick ----------------------------------------------------------------------------
    def step(
        self,
        *,
        gripper: GripperState | None = None,
        detections: Detections | None = None,
        motion: MotionState | None = None,
        proximity: Proximity | None = None,
    ) -> StepResult:
        """Advance one step. A None input means no new message: the last value is kept."""
        events: list[GoalStatus] = []
        if self._pending is not None:
            self._apply_pending(events)
        inp = self.inputs
        if gripper is not None:
            inp.gripper = gripper
        if detections is not None:
            inp.detections = detections
        if motion is not None:
            inp.motion = motion
        if proximity is not None:
            inp.proximity = proximity

        dyn = self.dyn
        self.stimuli.function(inp, dyn.s_beh)  # what apply() does, one call less
        self._goal_pulse()
        dyn.step()
        self.step_count += 1

        u, reading = dyn.u, self._reading
        reading.update()
        pursued = self.goal is not None and not self._reached
        if pursued:
            self._count_on(reading.patient_ons)
        for variable, value in reading.bound:
            setattr(inp, variable, value)
        if pursued and all(map(reading.flags.__getitem__, self._sources)):
            self._reached = True
            events.append(self._event(self.goal, "reached"))  # type: ignore[arg-type]
        if self._check_progress(events):  # neurons put back to rest
            reading.update()
        on = zip(reading.active, reading.read_active(u), strict=True)
        active = [(i, label, a) for (i, label), a in on]
        return StepResult(
            self.step_count,
            u.copy(),
            dyn.m.copy(),
            active,
            inp.target_color,
            inp.ground_color,
            events,
        )

    def _goal_pulse(self) -> None:
        """s_mot: the goal's amplitude on its sources while its pulse lasts, else 0 (written
        only when it changes: nothing else writes s_mot)."""
        s_mot = self.dyn.s_mot
        if self._pulse_left > 0 and self.goal is not None:
            s_mot[:] = 0.0
            s_mot[list(self.goal.sources)] = self.net.goal_amplitude
            self._pulse_left -= 1
            self._s_mot_set = True
        elif self._s_mot_set:
            s_mot[:] = 0.0
            self._s_mot_set = False
