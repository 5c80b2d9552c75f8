"""The node runtime every service uses: bus configuration, typed pub/sub, time and lockstep."""

from nad.services.runtime.config import BusConfigError, BusSettings, zenoh_config
from nad.services.runtime.node import Node
from nad.services.runtime.publisher import TypedPublisher
from nad.services.runtime.service_node import ServiceNode
from nad.services.runtime.ticker import Tick, TimeMode

__all__ = [
    "BusConfigError",
    "BusSettings",
    "Node",
    "ServiceNode",
    "Tick",
    "TimeMode",
    "TypedPublisher",
    "zenoh_config",
]
