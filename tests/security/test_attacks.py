"""An attacker with a valid login: every user of ``nad secure-bus`` tries every key of the
registry in every pattern (exact, ``*`` in each chunk, ``**``, ``$*``), as put, delete,
subscription, queryable, query and liveliness token. Each attempt is judged at the receiver: an
observer that reads every key sees nothing forged; a wildcard subscription hears nothing it may
not read; the operator's goal request is answered by the organization only; ``nad/alive/**``
holds no token but the services' own.

One secure router (mutual TLS, a certificate and login per user, the derived access control)
for the module, certificates made at test time.
"""

from __future__ import annotations

import contextlib
import threading
import time
from pathlib import Path

import pytest
import zenoh

from nad.bus_schemas.registry import DEFAULT_ROBOT, TOPICS, topic
from nad.services.dataflow import READ_ONLY, role
from nad.services.runtime import BusSettings, Node
from nad.tools.security.bus_acl import users
from tests.helpers.secure_bus import secure_router

ROBOT = DEFAULT_ROBOT
SETTLE_S = 5.0  # the longest wait for a message that is to arrive (a loaded CI host)


def variants(key: str) -> list[str]:
    """Key expressions that name ``key`` among others: every pattern an attacker would try."""
    chunks = key.split("/")
    out = ["**", f"{chunks[0]}/**", f"**/{chunks[-1]}", "/".join(chunks[:2]) + "/**"]
    out += [
        "/".join("*" if j == i else c for j, c in enumerate(chunks)) for i in range(len(chunks))
    ]
    out += [
        "/".join(f"{c[0]}$*" if j == i else c for j, c in enumerate(chunks))
        for i in range(len(chunks))
    ]
    if len(chunks) > 2:
        out.append("**/" + "/".join(chunks[-2:]))
    return [v for v in dict.fromkeys(out) if v != key]


def _keys() -> list[str]:
    return [t.key(ROBOT) for t in TOPICS if not t.query]


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    with secure_router(tmp_path_factory.mktemp("attack")) as (folder, _port, _group):
        yield folder


class Sessions:
    """One open bus session per user, closed at the end."""

    def __init__(self, folder: Path):
        self.folder, self.nodes = folder, {}

    def __call__(self, user: str) -> zenoh.Session:
        if user not in self.nodes:
            settings = BusSettings.from_env(
                env={}, zenoh_config_file=str(self.folder / f"{user}.json5"), connect_timeout_s=5.0
            )
            self.nodes[user] = Node(user, settings=settings, alive=False, bus_log=False).open()
        return self.nodes[user].session

    def close(self) -> None:
        for node in self.nodes.values():
            node.close()


@pytest.fixture
def sessions(secure):
    s = Sessions(secure)
    try:
        yield s
    finally:
        s.close()


def _put_until_heard(session, key: str, payload: bytes, heard: tuple[Heard, ...]) -> bool:
    """Put ``payload`` on ``key`` again (bounded) until each of ``heard`` has it: the allowed
    subscriptions are up once it arrives (an event, not a fixed wait)."""
    deadline = time.monotonic() + SETTLE_S
    while time.monotonic() < deadline:
        session.put(key, payload)
        if all(h.wait_for(payload, timeout_s=0.1) for h in heard):
            return True
    return False


class Heard:
    """Samples a subscriber got, and a wait for one of them."""

    def __init__(self):
        self.samples: list[tuple[str, str, bytes]] = []
        self.cond = threading.Condition()

    def __call__(self, sample: zenoh.Sample) -> None:
        with self.cond:
            self.samples.append((str(sample.key_expr), str(sample.kind), sample.payload.to_bytes()))
            self.cond.notify_all()

    def wait_for(self, payload: bytes, timeout_s: float = SETTLE_S) -> bool:
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while not any(p == payload for _k, _kind, p in self.samples):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
        return True

    def payloads(self) -> set[bytes]:
        with self.cond:
            return {p for _k, _kind, p in self.samples}


def _own_keys(user: str) -> set[str]:
    r = role(user)
    if r.grant == READ_ONLY:
        return set()
    return {topic(s).key(ROBOT) for s in r.publishes}


def _forge(s: zenoh.Session, user: str) -> bytes | None:
    """Every put and delete ``user`` may not make; then, if it may publish, a sentinel on its own
    key (returned): once that is heard, everything before it on the same link was."""
    own = _own_keys(user)
    for key in _keys():
        for expr in ([] if key in own else [key]) + variants(key):
            s.put(expr, f"forged {user} {expr}".encode())
            s.delete(expr)
    if not own:
        return None
    sentinel = f"sentinel {user}".encode()
    s.put(sorted(own)[0], sentinel)
    return sentinel


def test_no_forged_put_or_delete_reaches_anyone(sessions):
    # Witnesses read every key. A session hears its own puts without the router, so each witness
    # judges the others: first every other user, then each witness with the other one listening.
    witnesses = {"observer": Heard(), "recorder": Heard()}
    for user, heard in witnesses.items():
        sessions(user).declare_subscriber("nad/**", heard)
    rounds = [[u for u in users() if u not in witnesses], ["observer"], ["recorder"]]
    judged = 0
    for attackers in rounds:
        judges = [w for w in witnesses if w not in attackers]
        for heard in witnesses.values():
            heard.samples.clear()
        sentinels = {u: _forge(sessions(u), u) for u in attackers}
        for user, payload in sentinels.items():
            if payload is not None:
                assert witnesses[judges[0]].wait_for(payload), f"{user}'s own put never arrived"
        time.sleep(0.3)  # a margin for the read-only users, who have no sentinel
        for w in judges:
            forged = sorted(
                p.decode() for _k, _kind, p in witnesses[w].samples if p.startswith(b"forged")
            )
            assert not forged, f"{len(forged)} forged puts reached {w}, e.g. {forged[:5]}"
            deletes = sorted(k for k, kind, _p in witnesses[w].samples if "DELETE" in kind)
            assert not deletes, f"deletes by {attackers} reached {w} on {deletes[:5]}"
            judged += 1
    assert judged == 4


def test_a_subscription_hears_only_what_its_role_reads(sessions):
    listeners: dict[tuple[str, str], Heard] = {}
    for user in users():
        r = role(user)
        if r.reads_all:
            continue
        s = sessions(user)
        for expr in (
            "nad/**",
            "**",
            f"nad/{ROBOT}/*",
            f"nad/{ROBOT}/sim/truth",
            f"nad/{ROBOT}/cmd/*",
        ):
            listeners[(user, expr)] = Heard()
            s.declare_subscriber(expr, listeners[(user, expr)])
    reader = Heard()
    sessions("vision").declare_subscriber(
        f"nad/{ROBOT}/camera/image", reader
    )  # what vision may read
    witness = Heard()
    sessions("observer").declare_subscriber("nad/**", witness)
    put_by = {
        f"nad/{ROBOT}/sim/truth": "sim",
        f"nad/{ROBOT}/cmd/wheels": "motion",
        f"nad/{ROBOT}/camera/image": "sim",
    }
    for key, producer in put_by.items():
        allowed = (witness, reader) if key.endswith("camera/image") else (witness,)
        assert _put_until_heard(sessions(producer), key, f"secret {key}".encode(), allowed), (
            f"an allowed subscription never heard {key}"
        )
    time.sleep(0.3)  # a margin for puts that must not arrive: their absence gives no event
    for (user, expr), heard in listeners.items():
        r = role(user)
        got = {
            k for k, _kind, _p in heard.samples if put_by[k] != user
        }  # not its own, heard locally
        may = {k for k in got if k.split("/", 2)[2] in r.subscribes}
        assert got == may, f"{user} subscribed {expr} and heard {got - may}"


def _only_the_organization_answers(sessions, key: str, asker: str, may_ask) -> None:
    """The organization answers ``key``; every other user tries to answer it too, under every
    pattern. ``asker`` gets the organization's answer only; of the rest, only users ``may_ask``
    admits reach the organization's queryable at all."""
    asked_by: list[str] = []
    org = sessions("organization")
    org.declare_queryable(
        key,
        lambda q: (asked_by.append(q.payload.to_bytes().decode()), q.reply(key, b"organization")),
    )
    for user in users():
        if user == "organization" or "organization" in role(user).hosts:  # it answers, composed too
            continue
        if user == asker:  # its own queryable would answer its own query inside its session,
            continue  # never through the router: no access rule can (or needs to) stop that
        for expr in (key, *variants(key)):
            with contextlib.suppress(zenoh.ZError):
                sessions(user).declare_queryable(
                    expr, lambda q, u=user: q.reply(key, f"hijack {u}".encode())
                )
    time.sleep(0.3)  # a margin in which a wrongly allowed queryable would reach the router: a
    # denied declaration gives no event to wait on (the answers below are waited on)
    answers = set()
    deadline = time.monotonic() + SETTLE_S
    while "organization" not in answers and time.monotonic() < deadline:
        for reply in sessions(asker).get(
            key, payload=asker.encode(), target=zenoh.QueryTarget.ALL, timeout=1.0
        ):
            if reply.ok is not None:
                answers.add(reply.ok.payload.to_bytes().decode())
    assert answers == {"organization"}, answers
    for user in users():
        if not may_ask(user) and user != "organization":  # its own query is answered locally
            list(sessions(user).get(key, payload=user.encode(), timeout=0.3))
    assert set(asked_by) <= {u for u in users() if may_ask(u)}, asked_by


def test_only_the_organization_answers_a_goal_request_and_only_askers_reach_it(sessions):
    _only_the_organization_answers(
        sessions,
        f"nad/{ROBOT}/org/goal",
        "operator",
        lambda u: bool(role(u).asks) and role(u).grant != READ_ONLY,
    )


def test_only_the_organization_answers_for_its_kept_goal_status_and_only_readers_of_all_ask(
    sessions,
):
    """The goal status kept for late joiners: no other user can answer a recorder's fetch with a
    forged history, and only the roles that read every key (and may query) fetch it."""
    _only_the_organization_answers(
        sessions,
        f"nad/{ROBOT}/org/goal/status",
        "recorder",
        lambda u: role(u).reads_all and role(u).grant != READ_ONLY,
    )


def test_no_user_declares_another_services_liveliness_token(sessions):
    tokens = []
    services = [u for u in users() if role(u).announces]
    for user in users():
        for service in services:
            if service != user and service not in role(user).hosts:  # a composed user's are its own
                tokens.append(
                    sessions(user)
                    .liveliness()
                    .declare_token(f"nad/alive/{ROBOT}/{service}/forged{user}")
                )
        if role(user).announces:
            tokens.append(
                sessions(user).liveliness().declare_token(f"nad/alive/{ROBOT}/{user}/own")
            )
    for watcher in ("observer", "run"):  # each sees its own tokens locally: the other judges them
        found: set[str] = set()
        deadline = time.monotonic() + SETTLE_S
        while (
            len([k for k in found if k.endswith("/own")]) < len(services)
            and time.monotonic() < deadline
        ):
            found |= {
                str(r.ok.key_expr)
                for r in sessions(watcher).liveliness().get("nad/alive/**", timeout=1.0)
                if r.ok is not None
            }
        assert {f"nad/alive/{ROBOT}/{s}/own" for s in services} <= found
        forged = sorted(k for k in found if "forged" in k and not k.endswith(f"forged{watcher}"))
        assert not forged, f"{watcher} sees forged tokens: {forged[:5]}"
    for t in tokens:
        t.undeclare()
