"""The paper's three neuron states (Fig. 5), from behavioral activation u and motivation m.

excited:   u > 0  (the neuron is on: sigma(u) > 1/2), whatever its motivation;
motivated: m > 0 and not excited (motivation has reached it, its context has not, or not yet);
inactive:  neither.
"""

from __future__ import annotations

from collections.abc import Sequence

INACTIVE, MOTIVATED, EXCITED = "inactive", "motivated", "excited"
CODES = {INACTIVE: "i", MOTIVATED: "m", EXCITED: "e"}


def classify(u: float, m: float) -> str:
    if u > 0:
        return EXCITED
    if m > 0:
        return MOTIVATED
    return INACTIVE


def classify_all(u: Sequence[float], m: Sequence[float]) -> str:
    """One letter per neuron (i, m, e): compact for the page, which updates 100 times a second."""
    return "".join(CODES[classify(a, b)] for a, b in zip(u, m, strict=False))
