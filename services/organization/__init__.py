"""Organization service: two-layer neural attractor dynamics that sequence the robot's behaviors."""

from pathlib import Path

# Here, not in core or node: command lines (nad run, the console) name it without importing
# the network module and the dynamics (numpy), which would add numpy's import to their start-up.
DEFAULT_NETWORK = Path(__file__).with_name("networks") / "khepera.toml"
