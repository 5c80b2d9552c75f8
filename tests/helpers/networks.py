"""Network data for tests: a small valid network to change, and its neurons by label."""

from __future__ import annotations


def small_network() -> dict:
    """A small valid network: default -> motor -> success -> intention."""
    return {
        "parameters": {"tau": 2.0, "dt": 1.0, "h": -0.5, "c_mot": 0.35},
        "neuron": [
            {"number": 0, "label": "default", "category": "default"},
            {"number": 1, "label": "armUp", "category": "perceptual"},
            {
                "number": 2,
                "label": "raise",
                "category": "motor",
                "self": 0.25,
                "and": {"default": 0.25},
                "inhibited_by": {"raised": 0.5},
            },
            {
                "number": 3,
                "label": "raised",
                "category": "success",
                "self": 0.75,
                "and": {"raise": 0.2, "armUp": 0.2},
            },
            {
                "number": 4,
                "label": "iRaised",
                "category": "intention",
                "self": 0.75,
                "goal_source": 0.75,
                "and": {"raised": 0.25},
            },
        ],
        "stimulus": [
            {"neuron": "default", "when": "always", "amplitude": 0.3},
            {"neuron": "armUp", "when": "gripper.arm < 0.1", "amplitude": 0.75},
        ],
        "goal": {"raise": {"intention": "iRaised"}},
    }


def neuron(data, label):
    return next(n for n in data["neuron"] if n["label"] == label)
