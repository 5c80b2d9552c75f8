"""The Zenoh config file under the project's settings: what wins, what a bad file says, what
`nad secure-bus` writes, and the secure compose profile."""

from __future__ import annotations

import json
import stat

import jsonschema
import pytest
import yaml
import zenoh

from nad.bus_schemas.registry import late_joiner_keys
from nad.services.runtime.config import BusConfigError, BusSettings, zenoh_config
from nad.tools.launch.system import Options, compose_secure_text, processes
from nad.tools.security.bus_acl import users
from nad.tools.security.secure_bus import write_secure_bus
from tests.helpers.procs import REPO

FILE_EPS = {
    "connect": {"endpoints": ["tls/127.0.0.1:7500"]},
    "listen": {"endpoints": ["tls/127.0.0.1:7501"]},
}


def _file(tmp_path, body: str, name: str = "z.json5") -> str:
    path = tmp_path / name
    path.write_text(body)
    return str(path)


def test_endpoints_come_from_options_then_env_then_the_file_then_the_defaults(tmp_path):
    path = _file(tmp_path, "// a comment: JSON5\n" + json.dumps(FILE_EPS))
    env = {"NAD_ZENOH_CONFIG": path}
    assert BusSettings.from_env(env).connect == ("tls/127.0.0.1:7500",)
    assert BusSettings.from_env({**env, "NAD_CONNECT": "tcp/127.0.0.1:7600"}).connect == (
        "tcp/127.0.0.1:7600",
    )
    assert BusSettings.from_env(env, connect=("tcp/127.0.0.1:7700",)).connect == (
        "tcp/127.0.0.1:7700",
    )
    assert BusSettings.from_env({}).connect == ("tcp/127.0.0.1:7447",)
    # the router takes the file's listener and never the services' NAD_CONNECT
    router = BusSettings.for_router(env={**env, "NAD_CONNECT": "tcp/127.0.0.1:7600"})
    assert router.listen == ("tls/127.0.0.1:7501",) and router.connect == ("tls/127.0.0.1:7500",)


def test_the_file_is_the_base_and_the_projects_settings_are_written_over_it(tmp_path):
    path = _file(
        tmp_path,
        json.dumps(
            {
                "mode": "peer",
                "scouting": {"multicast": {"enabled": True}},
                "transport": {"auth": {"usrpwd": {"user": "u", "password": "p"}}},
            }
        ),
    )
    c = zenoh_config(BusSettings.from_env({}, zenoh_config_file=path))
    assert json.loads(c.get_json("mode")) == "client"
    assert json.loads(c.get_json("scouting/multicast/enabled")) is False
    assert json.loads(c.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]
    assert json.loads(c.get_json("transport/auth/usrpwd/user")) == "u"


@pytest.mark.parametrize(
    "body, says",
    [
        (None, "no such file"),
        ("{ mode: 'client', ", "expected identifier"),
        ("{ listen: { endpointz: [] } }", "line 1, column 13: unknown field `endpointz`"),
        (
            '{ connect: { endpoints: { client: "tcp/127.0.0.1:1" } } }',
            'string "tcp/127.0.0.1:1", expected a sequence',
        ),
    ],
)
def test_a_bad_file_is_an_error_naming_the_file_and_the_fault(tmp_path, body, says):
    path = str(tmp_path / "missing.json5") if body is None else _file(tmp_path, body)
    with pytest.raises(BusConfigError) as err:
        BusSettings.from_env({"NAD_ZENOH_CONFIG": path})
    assert path in str(err.value) and says in str(err.value) and ".rs:" not in str(err.value)


def _acl(folder) -> dict:
    return json.loads(
        zenoh.Config.from_file(str(folder / "router.json5")).get_json("access_control")
    )


def _allowed(acl: dict, user: str) -> dict[str, list[str]]:
    """Message kind -> keys the user's ingress rules allow."""
    ids = next(p["rules"] for p in acl["policies"] if p["subjects"] == [user])
    rules = {r["id"]: r for r in acl["rules"]}
    return {
        rules[i]["messages"][0]: rules[i]["key_exprs"]
        for i in ids
        if rules[i]["flows"] == ["ingress"]
    }


def test_secure_bus_writes_configs_zenoh_reads_with_private_passwords(tmp_path):
    written = write_secure_bus(tmp_path, mtls=True)
    assert {p.name for p in written} == {
        "users.txt",
        "router.json5",
        *(f"{u}.json5" for u in users()),
    }
    for path in written:
        assert stat.S_IMODE(path.stat().st_mode) == 0o600
        if path.suffix == ".json5":
            zenoh.Config.from_file(str(path))  # the bus library accepts every one
    acl = _acl(tmp_path)
    assert acl["enabled"] and acl["default_permission"] == "deny"
    # with --mtls a user's subject is its login and its own certificate's common name together
    motion_subject = next(s for s in acl["subjects"] if s["id"] == "motion")
    assert motion_subject["usernames"] == ["motion"] and motion_subject["cert_common_names"] == [
        "motion"
    ]
    motion = json.loads(
        zenoh.Config.from_file(str(tmp_path / "motion.json5")).get_json("transport/link/tls")
    )
    assert motion["connect_certificate"].endswith("/motion.pem")
    users_txt = dict(
        line.split(":", 1) for line in (tmp_path / "users.txt").read_text().splitlines()
    )
    motion_cfg = zenoh.Config.from_file(str(tmp_path / "motion.json5"))
    assert json.loads(motion_cfg.get_json("transport/auth/usrpwd/password")) == users_txt["motion"]
    assert len(set(users_txt.values())) == len(users())


def test_the_acl_allows_each_user_exactly_its_roles_keys_and_no_wildcard(tmp_path):
    write_secure_bus(tmp_path)
    acl = _acl(tmp_path)
    every = {user: _allowed(acl, user) for user in users()}
    assert every["motion"]["put"] == [
        "nad/khepera/cmd/wheels",
        "nad/khepera/cmd/arm",
        "nad/khepera/cmd/gripper",
        "nad/khepera/motion/state",
        "nad/khepera/motion/memory",
        "nad/khepera/log",
    ]
    # its goal requests, and the goal status it keeps for late joiners
    assert every["organization"]["declare_queryable"] == [
        "nad/khepera/org/goal",
        "nad/khepera/org/goal/status",
    ]
    # the recorder fetches the kept topics of every robot; of the others only the operator (who
    # reads every key too) may query them so
    assert every["recorder"]["query"] == ["nad/*/org/goal/status"] == late_joiner_keys()
    kept = set(late_joiner_keys())
    askers = [u for u, kinds in every.items() if kept & set(kinds.get("query", ()))]
    assert askers == ["recorder", "operator"]
    assert "declare_queryable" not in every["vision"] and "query" not in every["vision"]
    assert set(every["observer"]) == {
        "declare_subscriber",
        "declare_liveliness_subscriber",
        "liveliness_query",
    }
    assert every["vision"]["liveliness_token"] == ["nad/alive/khepera/vision/*"]
    assert not any("delete" in kinds for kinds in every.values())
    for user, kinds in every.items():  # wildcards only where a role reads every key or token
        for kind, keys in kinds.items():
            late = late_joiner_keys() if user in askers and kind == "query" else []
            wild = [
                k
                for k in keys
                if "*" in k and k not in ("nad/**", "nad/alive/**", *late) and not k.endswith("/*")
            ]
            assert not wild, f"{user} {kind}: {wild}"


def test_with_several_robots_each_robot_has_its_own_users_and_keys(tmp_path):
    written = {p.name for p in write_secure_bus(tmp_path, robots=("r1", "r2"))}
    assert {"r1-motion.json5", "r2-vision.json5", "sim.json5", "observer.json5"} <= written
    assert "motion.json5" not in written
    acl = _acl(tmp_path)
    r1 = _allowed(acl, "r1-motion")
    assert all(k.startswith("nad/r1/") for k in r1["put"]) and "nad/r1/cmd/wheels" in r1["put"]
    sim = _allowed(acl, "sim")
    assert {"nad/r1/sensors/proximity", "nad/r2/sensors/proximity", "nad/clock"} <= set(sim["put"])


def test_every_process_of_a_run_gets_its_own_config():
    configs = {"router": "/s/router.json5", "motion": "/s/motion.json5", "sim": "/s/sim.json5"}
    plan = {p.name: p.args for p in processes(Options(zenoh_configs=configs))}
    assert plan["motion"][-2:] == ("--zenoh-config", "/s/motion.json5")
    assert plan["router"][-2:] == ("--zenoh-config", "/s/router.json5")
    assert "--zenoh-config" not in plan["vision"]


def test_the_secure_compose_profile_is_generated_and_valid():
    path = REPO / "compose.secure.yaml"
    assert path.read_text() == compose_secure_text(), (
        "regenerate: python -m nad.tools.launch.system --secure > compose.secure.yaml"
    )
    base, secure = (
        yaml.safe_load((REPO / n).read_text()) for n in ("compose.yaml", "compose.secure.yaml")
    )
    assert set(secure["services"]) == set(base["services"])
    merged = {
        "name": "nad",
        "services": {n: base["services"][n] | s for n, s in secure["services"].items()},
    }
    schema = json.loads((REPO / "tests" / "data" / "compose" / "compose-spec.json").read_text())
    jsonschema.Draft7Validator(schema).validate(merged)
    assert "tls/0.0.0.0:7447" in secure["services"]["router"]["command"]
    for name, svc in secure["services"].items():
        expected = "/secure/router.json5" if name == "router" else f"/secure/{name}.json5"
        assert svc["environment"]["NAD_ZENOH_CONFIG"] == expected
        assert name == "router" or svc["environment"]["NAD_CONNECT"] == "tls/router:7447"
        mounted = {v.split(":")[0].removeprefix("./secure/") for v in svc["volumes"]}
        assert "users.txt" not in mounted or name == "router", (
            f"{name} mounts the password dictionary"
        )
        others = {f"{u}.json5" for u in users()} - {f"{name}.json5"}
        assert not mounted & others, f"{name} mounts another user's config: {mounted & others}"
