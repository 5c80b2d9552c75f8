"""The secure bus's access control, derived from the dataflow (``nad.services.dataflow``).

Deny by default, allow exactly: each user is one role of the dataflow, and the router lets in
only the messages its role declares, on the exact keys of its robots:

- ``put`` on what it publishes; ``delete`` for no one;
- ``declare_subscriber`` on what it reads (``nad/**`` for a role that reads every key);
- ``query`` on what it asks; ``declare_queryable`` and ``reply`` on what it answers;
- topics kept for late joiners (the registry's ``history``): their publisher also answers a query on
  the key, and a role that reads every key may query them, for every robot (``nad/*/<suffix>``:
  nothing it could not read live, and no other queryable is under such a key);
- ``liveliness_token`` on its own token ``nad/alive/<robot>/<role>/*``; liveliness subscribers
  and queries under ``nad/alive/**`` for the roles that watch;
- a ``read-only`` role (console, observer) only subscribes (and the console declares its token);
- a composed process (the dataflow's compositions: ``robot``, organization + vision + motion in
  one process) is one user whose grants are the union of its members', their tokens included.

Why no wildcard gets around it: Zenoh applies an allow rule to a message only where the rule's
key expression *includes* the message's (``nad/khepera/cmd/wheels`` includes no ``nad/*/cmd/wheels``,
``**/wheels`` or ``nad/khepera/cmd/$*``), so a put, subscription or query on a wider key than
declared finds no rule and falls to the default, deny. Egress (what the router hands on) is
allowed: every message it forwards came in through an ingress rule, to a subscriber, queryable
or querier that an ingress rule let declare itself.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from nad.bus_schemas.registry import DEFAULT_ROBOT, ROOT, late_joiner_keys, topic, with_history
from nad.services.dataflow import COMPOSED, READ_ONLY, ROLES, Role
from nad.services.dataflow import role as role_named
from nad.services.runtime.liveliness import ALIVE_PREFIX

EVERY_KEY = f"{ROOT}/**"
EVERY_TOKEN = f"{ALIVE_PREFIX}/**"


def user_name(role: Role, robot: str | None) -> str:
    """A per-robot role's user in a bus of several robots is ``<robot>-<role>``."""
    return role.name if robot is None else f"{robot}-{role.name}"


def users(robots: tuple[str, ...] = ()) -> tuple[str, ...]:
    """Every user, in the dataflow's order: per robot ``R-<role>`` where ``robots`` are named."""
    return tuple(name for name, _role, _scope in _users(robots, DEFAULT_ROBOT))


def _users(robots: tuple[str, ...], home: str) -> list[tuple[str, Role, tuple[str, ...]]]:
    """(user, role, the robots whose keys it touches). A shared role touches every robot's and
    its own robot's (``home``: the ``--robot`` of the shared processes, where their log and
    liveliness token go)."""
    out: list[tuple[str, Role, tuple[str, ...]]] = []
    for r in (*ROLES, *COMPOSED.values()):
        if r.per_robot and robots:
            out += [(user_name(r, robot), r, (robot,)) for robot in robots]
        elif r.per_robot:
            out.append((r.name, r, (home,)))
        else:
            out.append((r.name, r, tuple(dict.fromkeys((*robots, home)))))
    return out


def _keys(suffixes: Iterable[str], scope: tuple[str, ...]) -> list[str]:
    keys: list[str] = []
    for s in suffixes:
        t = topic(s)
        keys += [t.key(robot) for robot in scope] if t.per_robot else [t.key()]
    return list(dict.fromkeys(keys))


def _foreign(templates: Iterable[str], scope: tuple[str, ...]) -> list[str]:
    """Keys outside the registry (``{robot}`` filled in for each robot of ``scope``)."""
    return list(dict.fromkeys(t.format(robot=r) for t in templates for r in scope))


def _token_robots(role: Role, member: Role, scope: tuple[str, ...]) -> tuple[str, ...]:
    """Where ``member`` (``role`` itself, or a member it hosts) says it is up: a shared one under
    the home robot (the last of ``scope``), a per-robot one under each robot it serves (a shared
    process of several robots, the simulator's with the robots' services: each robot's)."""
    if not member.per_robot:
        return scope[-1:]
    return scope[:-1] if not role.per_robot and len(scope) > 1 else scope


def allowed(
    role: Role, scope: tuple[str, ...], granted: Iterable[str] = ()
) -> dict[str, list[str]]:
    """Message kind -> the exact key expressions ``role`` may use for it (ingress); ``granted``:
    the suffixes of its ``publishes_if_granted`` that this bus grants it."""
    subscribe = ([EVERY_KEY] if role.reads_all else _keys(role.subscribes, scope)) + _foreign(
        role.foreign_reads, scope
    )
    watch = [EVERY_TOKEN] if role.watches else []
    # its own token only: a read-only console still says it is up, as nothing else
    # (a composed process's: those of the members it hosts)
    hosted = [m for m in map(role_named, role.hosts or (role.name,)) if m.announces]
    token = [
        f"{ALIVE_PREFIX}/{r}/{m.name}/*" for m in hosted for r in _token_robots(role, m, scope)
    ]
    allow = {
        "declare_subscriber": subscribe,
        "liveliness_token": token,
        "declare_liveliness_subscriber": watch,
        "liveliness_query": watch,
    }
    if role.grant != READ_ONLY:
        published = (*role.publishes, *granted)
        kept = [t.suffix for t in with_history() if t.suffix in published]
        answers = _keys((*role.answers, *kept), scope)
        puts = _keys(published, scope) + _foreign(role.foreign_publishes, scope)
        allow |= {
            "put": puts,
            "query": _keys(role.asks, scope) + (late_joiner_keys() if role.reads_all else []),
            "declare_queryable": answers,
            "reply": answers,
        }
    return {kind: keys for kind, keys in allow.items() if keys}


def check_grants(grants: Mapping[str, Iterable[str]]) -> None:
    """Refuse a grant the dataflow does not offer (ValueError naming it)."""
    for name, suffixes in grants.items():
        r = role_named(name)
        for s in suffixes:
            if s not in r.publishes_if_granted:
                offered = ", ".join(f"{x.name}={p}" for x in ROLES for p in x.publishes_if_granted)
                raise ValueError(
                    f"--grant {name}={s}: not offered; the grants there are: {offered}"
                )


def access_control(
    robots: tuple[str, ...] = (),
    home: str = DEFAULT_ROBOT,
    cert_names: bool = False,
    grants: Mapping[str, Iterable[str]] | None = None,
) -> dict:
    """The router's ``access_control`` section: one subject per user (its login, and with
    ``cert_names`` the common name of its client certificate too: both must match), default deny;
    ``grants``: role -> suffixes of its ``publishes_if_granted`` this bus lets it publish."""
    grants = grants or {}
    check_grants(grants)
    rules = [
        {
            "id": "egress",
            "permission": "allow",
            "flows": ["egress"],
            "messages": [
                "put",
                "delete",
                "declare_subscriber",
                "query",
                "reply",
                "declare_queryable",
                "liveliness_token",
                "liveliness_query",
                "declare_liveliness_subscriber",
            ],
            "key_exprs": ["**"],
        }
    ]
    subjects, policies = [], []
    for user, r, scope in _users(robots, home):
        ids = []
        for kind, keys in allowed(r, scope, grants.get(r.name, ())).items():
            ids.append(f"{user}:{kind}")
            rules.append(
                {
                    "id": ids[-1],
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": [kind],
                    "key_exprs": keys,
                }
            )
        subjects.append(
            {
                "id": user,
                "usernames": [user],
                **({"cert_common_names": [user]} if cert_names else {}),
            }
        )
        policies.append({"rules": ["egress", *ids], "subjects": [user]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
