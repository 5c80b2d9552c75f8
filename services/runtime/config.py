"""One builder for every Zenoh session the project opens.

Safe by default: multicast scouting off and explicit loopback endpoints, so nothing leaves the
machine unless the user names other endpoints (``--connect``/``--listen`` or ``NAD_CONNECT``,
``NAD_LISTEN``, ``NAD_MODE``).

A Zenoh JSON5 config file (``--zenoh-config FILE`` or ``NAD_ZENOH_CONFIG``) adds what the bus
library itself offers for a bus opened beyond one machine: TLS, user/password authentication,
access control. It is the base the project's settings are written over: the mode is always the
service's, multicast scouting is always off, and the endpoints are ``--connect``/``--listen``,
else ``NAD_CONNECT``/``NAD_LISTEN``, else the file's, else the loopback defaults.

Byte budgets: a session takes no message bigger than the largest any key may carry
(``transport/link/rx/max_message_size``, from the registry's ``max_bytes``; a file may set it
lower), and a node's inbox holds at most ``--inbox-messages`` / ``--inbox-bytes``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
from dataclasses import dataclass, field

import zenoh

from nad.bus_schemas.registry import MAX_MESSAGE_BYTES
from nad.services.runtime.inbox import INBOX_BYTES, INBOX_MESSAGES
from nad.services.runtime.log import LOG_LEVELS

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
ZENOH_CONFIG_ENV = "NAD_ZENOH_CONFIG"
MODES = ("client", "peer", "router")
_ENDPOINT = re.compile(r"^(tcp|udp|tls|quic|unixsock-stream|ws)/\S+$")
# The largest Zenoh message a session takes in: the largest payload plus room for the key,
# encoding and framing. A bigger one is dropped by the receiving link (which stays up).
ZENOH_MAX_MESSAGE = MAX_MESSAGE_BYTES + 64 * 1024
SHM_POOL_BYTES = 4 * 1024 * 1024  # a session's shared-memory pool for its big messages
_DATA_QUEUE = "transport/link/tx/queue/size/data"
DATA_QUEUE_BATCHES = 16  # the most the library takes
_SIZE = re.compile(r"^\s*(\d+)\s*([KMG]i?B?|B)?\s*$", re.I)
_UNITS = {"": 1, "B": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30}


class BusConfigError(ValueError):
    """A bus setting is invalid; the message names the setting."""


@dataclass(frozen=True)
class BusSettings:
    """How a node joins the bus: Zenoh mode, loopback endpoints, timeouts, a base config file and
    its inbox bounds."""

    mode: str = "client"
    connect: tuple[str, ...] = (DEFAULT_ROUTER,)
    listen: tuple[str, ...] = ()
    connect_timeout_s: float = 10.0
    zenoh_config_file: str | None = None  # the base the settings are written over
    extra: dict[str, str] = field(default_factory=dict)  # "a/b/c" -> json5 value
    inbox_messages: int = INBOX_MESSAGES  # a node's inbox bounds (see inbox)
    inbox_bytes: int = INBOX_BYTES

    def __post_init__(self) -> None:
        if self.inbox_messages < 1:
            raise BusConfigError(f"inbox-messages: must be >= 1, got {self.inbox_messages}")
        if self.inbox_bytes < 1:
            raise BusConfigError(f"inbox-bytes: must be >= 1 byte, got {self.inbox_bytes}")
        if self.mode not in MODES:
            raise BusConfigError(f"mode: {self.mode!r} is not one of {', '.join(MODES)}")
        for name in ("connect", "listen"):
            for ep in getattr(self, name):
                if not _ENDPOINT.match(ep):
                    raise BusConfigError(
                        f"{name}: {ep!r} is not an endpoint like 'tcp/127.0.0.1:7447'"
                    )
        if self.connect_timeout_s <= 0:
            raise BusConfigError("connect_timeout: must be > 0 seconds")

    @classmethod
    def for_mode(cls, mode: str, connect=None, listen=None, **kw) -> BusSettings:
        """Defaults per mode: clients connect to the local router, a router listens on 7447,
        a peer listens on an ephemeral loopback port (a peer without a listener hears nothing)."""
        path = kw.get("zenoh_config_file")
        if path:  # the file's endpoints stand in for the defaults
            base = load_zenoh_file(path)
            connect = _file_endpoints(base, "connect", mode, path) if connect is None else connect
            listen = _file_endpoints(base, "listen", mode, path) if listen is None else listen
        if mode == "router":
            connect = () if connect is None else connect
            listen = (DEFAULT_ROUTER,) if listen is None else listen
        elif mode == "peer":
            connect = (DEFAULT_ROUTER,) if connect is None else connect
            listen = ("tcp/127.0.0.1:0",) if listen is None else listen
        else:
            connect = (DEFAULT_ROUTER,) if connect is None else connect
            listen = () if listen is None else listen
        return cls(mode=mode, connect=tuple(connect), listen=tuple(listen), **kw)

    @classmethod
    def from_env(cls, env=None, **overrides) -> BusSettings:
        env = os.environ if env is None else env
        mode = overrides.pop("mode", None) or env.get("NAD_MODE") or "client"
        connect = overrides.pop("connect", None) or _split(env.get("NAD_CONNECT"))
        listen = overrides.pop("listen", None) or _split(env.get("NAD_LISTEN"))
        path = overrides.pop("zenoh_config_file", None) or env.get(ZENOH_CONFIG_ENV) or None
        return cls.for_mode(
            mode, connect=connect, listen=listen, zenoh_config_file=path, **overrides
        )

    @classmethod
    def for_router(
        cls, connect=None, listen=None, zenoh_config_file: str | None = None, env=None
    ) -> BusSettings:
        """The router's settings: its own options and the config file (NAD_ZENOH_CONFIG too), never
        NAD_CONNECT/NAD_LISTEN, which the services started beside it are given."""
        env = os.environ if env is None else env
        path = zenoh_config_file or env.get(ZENOH_CONFIG_ENV) or None
        return cls.for_mode("router", connect=connect, listen=listen, zenoh_config_file=path)


def _split(value: str | None) -> tuple[str, ...] | None:
    if not value:
        return None
    return tuple(v.strip() for v in value.split(",") if v.strip())


_RUST_LOCATION = re.compile(r"\s+at /\S+\.rs:\d+\.?")


_JSON_FAULT = re.compile(
    r'JSON error: Message \{ msg: "(.*)", location: Some\(Location \{ line: (\d+), column: (\d+) \}\) \}',
    re.S,
)


def _clean(err: Exception) -> str:
    """The bus library's message without the location in its own sources; a fault in a config
    file as ``line L, column C: what``."""
    text = _RUST_LOCATION.sub("", str(err)).strip()
    fault = _JSON_FAULT.search(text)
    if fault:
        what, line, column = fault.groups()
        text = f"line {line}, column {column}: {what.replace(chr(92) + chr(34), chr(34))}"
    return text


def load_zenoh_file(path: str) -> zenoh.Config:
    """The Zenoh config in ``path``, or a BusConfigError naming the file and the fault."""
    if not os.path.isfile(path):
        raise BusConfigError(
            f"zenoh config {path}: no such file ({ZENOH_CONFIG_ENV} or --zenoh-config)"
        )
    try:
        config = zenoh.Config.from_file(path)
    except Exception as err:  # zenoh raises its own ZError
        raise BusConfigError(f"zenoh config {path}: {_clean(err)}") from None
    for name in _FILE_FIELDS:  # the library would only say the session could not open
        named = json.loads(config.get_json(name))
        if isinstance(named, str) and named and not os.path.isfile(named):
            raise BusConfigError(f"zenoh config {path}: {name}: no such file {named}")
    return config


# The fields of a Zenoh config that name a file (certificates, keys, the user dictionary).
_FILE_FIELDS = tuple(
    f"transport/link/tls/{name}"
    for name in (
        "root_ca_certificate",
        "listen_certificate",
        "listen_private_key",
        "connect_certificate",
        "connect_private_key",
    )
) + ("transport/auth/usrpwd/dictionary_file",)


def _file_endpoints(base: zenoh.Config, name: str, mode: str, path: str) -> tuple[str, ...] | None:
    """The file's ``connect``/``listen`` endpoints for ``mode``; None where it names none (the
    library's own defaults listen on every interface, never taken)."""
    value = json.loads(base.get_json(f"{name}/endpoints"))
    if value == json.loads(zenoh.Config().get_json(f"{name}/endpoints")):
        return None
    if isinstance(value, dict):  # per mode
        value = value.get(mode)
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise BusConfigError(f"zenoh config {path}: {name}/endpoints: not a list of endpoints")
    return tuple(value) or None


def zenoh_config(settings: BusSettings) -> zenoh.Config:
    c = (
        load_zenoh_file(settings.zenoh_config_file)
        if settings.zenoh_config_file
        else zenoh.Config()
    )
    c.insert_json5("mode", json.dumps(settings.mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    c.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    if settings.mode == "client" and settings.connect:
        c.insert_json5("connect/timeout_ms", str(int(settings.connect_timeout_s * 1000)))
        c.insert_json5(
            "connect/retry",
            json.dumps({"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}),
        )
    if c.get_json("transport/shared_memory") == zenoh.Config().get_json("transport/shared_memory"):
        # The library's default copies every message over 3 KiB (camera frames, org/state) into a
        # shared-memory pool of 16 MiB per publishing session, which every receiver on the machine
        # maps: tens of MB resident per process. Turned off, a camera frame came over 2 s late on
        # a loaded host and a lockstep tick fired without it (a slow reader's link filling up).
        # A pool of 4 MiB (70 camera frames in flight) keeps the hand-off; a config file may set
        # its own.
        c.insert_json5(
            "transport/shared_memory/transport_optimization/pool_size", str(SHM_POOL_BYTES)
        )
    rx_max = json.loads(c.get_json("transport/link/rx/max_message_size"))
    c.insert_json5("transport/link/rx/max_message_size", str(min(rx_max, ZENOH_MAX_MESSAGE)))
    if c.get_json(_DATA_QUEUE) == zenoh.Config().get_json(_DATA_QUEUE):
        # The library's default holds 2 batches (64 KiB each) per link for ordinary data: two
        # camera frames. A burst of more (the simulator's frames of several robots in one tick,
        # put on the link as the world process does) made every further put wait its 1 ms
        # before being dropped (the recorder missed 14 of 756 frames of two robots). Batches
        # are allocated as used: a quiet link holds no more.
        c.insert_json5(_DATA_QUEUE, str(DATA_QUEUE_BATCHES))
    for key, value in settings.extra.items():
        c.insert_json5(key, value)
    return c


def parse_size(text: str) -> int:
    """Bytes from ``33554432``, ``32M``, ``32MiB``, ``512K`` or ``1G`` (binary units)."""
    m = _SIZE.match(text)
    if not m:
        raise ValueError(f"{text!r} is not a size like 33554432, 512K, 32M or 1G")
    unit = (m.group(2) or "").upper()[:1]
    return int(m.group(1)) * _UNITS[unit if unit != "B" else ""]


def size_arg(text: str) -> int:
    """:func:`parse_size` as an argparse type (its message on a bad value)."""
    try:
        return parse_size(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_bus_arguments(parser) -> None:
    g = parser.add_argument_group("bus")
    g.add_argument(
        "--mode", choices=MODES, help="zenoh session mode (default: client, env NAD_MODE)"
    )
    g.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (default {DEFAULT_ROUTER}, env NAD_CONNECT)",
    )
    g.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help="endpoint to listen on, repeatable (default: none for clients, env NAD_LISTEN)",
    )
    g.add_argument(
        "--zenoh-config",
        metavar="FILE",
        help=f"Zenoh JSON5 config (TLS, authentication, access control) under the project's "
        f"settings (env {ZENOH_CONFIG_ENV}; see docs/security.md)",
    )
    g.add_argument(
        "--robot",
        default="khepera",
        help="robot name in the keys nad/<robot>/... (default khepera)",
    )
    g.add_argument("--log-level", default="info", choices=LOG_LEVELS)
    g.add_argument(
        "--inbox-bytes",
        type=size_arg,
        metavar="SIZE",
        help=f"payload bytes the service queues at most, 512K, 32M, 1G ... (default "
        f"{INBOX_BYTES >> 20}M); more input is dropped and counted",
    )
    g.add_argument(
        "--inbox-messages",
        type=int,
        metavar="N",
        help=f"messages the service queues at most (default {INBOX_MESSAGES})",
    )


def settings_from_args(args, connect_timeout_s: float = 10.0) -> BusSettings:
    budgets = {
        name: value
        for name in ("inbox_messages", "inbox_bytes")
        if (value := getattr(args, name, None)) is not None
    }
    return BusSettings.from_env(
        **budgets,
        mode=getattr(args, "mode", None),
        connect=getattr(args, "connect", None),
        listen=getattr(args, "listen", None),
        connect_timeout_s=connect_timeout_s,
        zenoh_config_file=getattr(args, "zenoh_config", None),
    )


def bus_open_error(err: Exception, settings: BusSettings) -> str:
    """What a failed ``zenoh.open`` means, for a person: the bus library's message without the
    location in its own Rust sources, and where a router was expected."""
    if isinstance(err, BusConfigError):
        return str(err)
    text = _clean(err)
    if "Unable to connect" in text:
        if settings.zenoh_config_file:
            return (
                f"cannot reach the bus: no router at {', '.join(settings.connect)} let this "
                f"session in (is `nad router` running there? does it trust the certificate "
                f"and the user/password of {settings.zenoh_config_file}?)"
            )
        return (
            f"cannot reach the bus: no router answers at {', '.join(settings.connect)} "
            "(is `nad router` running there? "
            "NAD_CONNECT or --connect names another)"
        )
    return f"cannot open the bus: {text}"
