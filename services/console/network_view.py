"""A network file -> the page's description of it: neurons by category row, couplings, goals.

Works for any network file the organization accepts: everything comes from ``load_network``
(plus the optional neuron descriptions of the raw file), nothing is Khepera-specific.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from nad.services.organization.network import Network, load_network

# Rows of Fig. 5, top to bottom. The default neuron is a context like a percept: first row.
ROWS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("perception", ("default", "perceptual")),
    ("success", ("success",)),
    ("inter", ("inter",)),
    ("motor", ("motor",)),
    ("intention", ("intention",)),
)


def _descriptions(path: str) -> dict[str, str]:
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return {}
    out = {}
    for entry in data.get("neuron", []):
        if isinstance(entry, dict) and isinstance(entry.get("description"), str):
            out[str(entry.get("label"))] = entry["description"]
    return out


def _edges(mat: sp.csr_matrix, kind: str, diagonal: bool = False) -> list[dict[str, Any]]:
    """Row = receiver: ``mat[i, j]`` is j acting on i, so an edge runs from j to i."""
    coo = mat.tocoo()
    return [
        {"from": int(j), "to": int(i), "kind": kind, "w": round(float(w), 4)}
        for i, j, w in zip(coo.row, coo.col, coo.data, strict=True)
        if w != 0 and (diagonal or i != j)
    ]


def row_of(category: str) -> int:
    for k, (_, cats) in enumerate(ROWS):
        if category in cats:
            return k
    return len(ROWS)  # an unknown category gets a row of its own below


def describe(net: Network) -> dict[str, Any]:
    """The JSON the page draws the network from."""
    desc = _descriptions(net.path)
    diag = net.A.diagonal()
    neurons = [
        {
            "index": i,
            "label": label,
            "category": cat,
            "row": row_of(cat),
            "self": round(float(diag[i]), 4),
            "source": round(float(net.M[i]), 4),
            "description": desc.get(label, ""),
        }
        for i, (label, cat) in enumerate(zip(net.labels, net.categories, strict=True))
    ]
    rows = [name for name, _ in ROWS]
    if any(n["row"] == len(ROWS) for n in neurons):
        rows.append("other")
    couplings = _edges(net.A, "A") + _edges(net.H, "H") + _edges(net.gamma, "gamma")
    couplings += [
        {"from": int(i), "to": int(i), "kind": "M", "w": round(float(net.M[i]), 4)}
        for i in np.flatnonzero(net.M > 0)
    ]
    labels = net.labels
    goals = [
        {
            "name": g.name,
            "description": g.description,
            "intention": None if g.intention is None else labels[g.intention],
            "params": [{"name": p, "values": sorted(net.parameter_values[p])} for p in g.params],
        }
        for g in net.goals.values()
    ]
    return {
        "name": net.name,
        "path": net.path,
        "sha256": net.sha256,
        "n": net.n,
        "rows": rows,
        "neurons": neurons,
        "couplings": couplings,
        "goals": goals,
    }


def load_description(path: str | Path) -> tuple[Network, dict[str, Any]]:
    """Load and describe a network file; a bad file raises NetworkError (a ValueError)."""
    net = load_network(path)
    return net, describe(net)
