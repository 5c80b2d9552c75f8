"""Goals: named intentions with parameters, resolved to the motivational sources they stimulate.

The goal table is data in the network file (``[goal.<name>]`` and ``[parameter.<kind>]``):
``deliver(object=green, ground=lightblue)`` stimulates the sources of iDeterminedGreenTarget,
iDeterminedLightblueGround and iDelivered (87, 92, 104) with one pulse.
"""

from __future__ import annotations

from dataclasses import dataclass

from nad.services.organization.network import Network


class GoalError(ValueError):
    """A goal request that names an unknown goal or parameter; the message lists what is valid."""


@dataclass(frozen=True)
class ResolvedGoal:
    """A goal with its parameters checked and its source neurons found."""

    name: str
    params: dict[str, str]
    sources: tuple[int, ...]


class GoalBook:
    """The network's goals: lists and describes them and resolves a request's name and parameters
    into source neurons."""

    def __init__(self, net: Network):
        self.net = net

    def names(self) -> list[str]:
        return sorted(self.net.goals)

    def signature(self, name: str) -> str:
        goal = self.net.goals[name]
        args = ", ".join(f"{p}={'|'.join(self.net.parameter_values[p])}" for p in goal.params)
        return f"{name}({args})"

    def catalogue(self) -> str:
        return "; ".join(self.signature(name) for name in self.names())

    def resolve(self, name: str, params: dict[str, str]) -> ResolvedGoal:
        if name not in self.net.goals:
            raise GoalError(f"unknown goal {name!r}; valid goals: {self.catalogue()}")
        goal = self.net.goals[name]
        unknown = sorted(set(params) - set(goal.params))
        if unknown:
            raise GoalError(
                f"goal {name!r} takes no parameter {', '.join(map(repr, unknown))}; "
                f"usage: {self.signature(name)}"
            )
        sources: list[int] = []
        for kind in goal.params:
            if kind not in params:
                raise GoalError(
                    f"goal {name!r} needs parameter {kind!r}; usage: {self.signature(name)}"
                )
            values = self.net.parameter_values[kind]
            if params[kind] not in values:
                raise GoalError(
                    f"{kind}={params[kind]!r} is not valid for goal {name!r}; "
                    f"valid: {', '.join(values)}"
                )
            sources.append(values[params[kind]])
        if goal.intention is not None:
            sources.append(goal.intention)
        return ResolvedGoal(name, {k: params[k] for k in goal.params}, tuple(sources))
