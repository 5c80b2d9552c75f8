"""Some of an array's doubles read or written as Python floats in one ``struct`` call.

Per tick the organization moves a few dozen of its neurons' values between numpy and Python.
numpy does that element by element with its type and shape machinery: ``ndarray.tolist()``
makes a float for all n neurons (~110 instructions each), filling an array from a list costs
~300 a value. A struct format of the chosen doubles with pad bytes between them reads or writes
only those, ~100 instructions a value, the 8 bytes of each as they are (-0.0 and NaN included).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any


def layout(chosen: list[int], n: int) -> str:
    """The struct format of the doubles at ``chosen`` (ascending) of n contiguous native doubles
    (numpy's float64): pad bytes between them, which ``pack_into`` fills with zeros (0.0) and
    ``unpack_from`` skips."""
    parts, at = [], 0
    for i in chosen:
        if i < at:
            raise ValueError(f"indices must ascend without repeats, got {i} after {at - 1}")
        if i > at:
            parts.append(f"{8 * (i - at)}x")
        parts.append("d")
        at = i + 1
    if n < at:
        raise ValueError(f"index {at - 1} beyond {n} values")
    if n > at:
        parts.append(f"{8 * (n - at)}x")
    return "@" + "".join(parts)


class Chosen:
    """The values at ``chosen`` of an array of n doubles, read in one call (``read(array)``, a
    tuple in the order of ``indices``); ``at[i]`` is neuron i's place in that tuple."""

    def __init__(self, chosen: list[int], n: int):
        self.indices = sorted(set(chosen))
        self.at = {i: k for k, i in enumerate(self.indices)}
        # Any: a numpy array (its buffer), which numpy's stubs do not declare a Buffer
        self.read: Callable[[Any], tuple[float, ...]] = struct.Struct(
            layout(self.indices, n)
        ).unpack_from
