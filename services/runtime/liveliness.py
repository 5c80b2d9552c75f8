"""Liveliness tokens: ``nad/alive/<robot>/<service>/<session id>`` says a service is wired and ready."""

from __future__ import annotations

from collections.abc import Callable

import zenoh

ALIVE_PREFIX = "nad/alive"


def declare_alive(session: zenoh.Session, robot: str, service: str) -> zenoh.LivelinessToken:
    zid = str(session.info.zid())[:8]
    return session.liveliness().declare_token(f"{ALIVE_PREFIX}/{robot}/{service}/{zid}")


def live_instances(
    session: zenoh.Session, robot: str, timeout_s: float = 0.5
) -> set[tuple[str, str]]:
    """(service, session id) of every token up for ``robot``: a restarted service shows with a
    new session id beside a dead one's not yet expired."""
    found = set()
    for reply in session.liveliness().get(f"{ALIVE_PREFIX}/{robot}/*/*", timeout=timeout_s):
        if reply.ok is not None:
            parts = str(reply.ok.key_expr).split("/")
            found.add((parts[3], parts[4]))
    return found


def watch_alive(
    session: zenoh.Session, robot: str, on_service: Callable[[str], None]
) -> zenoh.Subscriber:
    """Call ``on_service(name)`` (on Zenoh's thread: hand off only) for every token of ``robot``
    up now (history) or declared later; undeclare the returned subscriber to stop."""

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            on_service(str(sample.key_expr).split("/")[3])

    return session.liveliness().declare_subscriber(
        f"{ALIVE_PREFIX}/{robot}/*/*", on_token, history=True
    )
