"""Every Zenoh session the project opens is loopback-only with multicast scouting off by default."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from nad.services.runtime.config import SHM_POOL_BYTES, BusConfigError, BusSettings, zenoh_config

REPO = Path(__file__).resolve().parents[2]


def _cfg(settings: BusSettings) -> dict:
    c = zenoh_config(settings)
    return {
        k: json.loads(c.get_json(k))
        for k in ("mode", "scouting/multicast/enabled", "listen/endpoints", "connect/endpoints")
    }


@pytest.mark.parametrize("mode", ["client", "peer", "router"])
def test_defaults_are_loopback_without_multicast(mode):
    cfg = _cfg(BusSettings.for_mode(mode))
    assert cfg["mode"] == mode
    assert cfg["scouting/multicast/enabled"] is False
    for ep in cfg["listen/endpoints"] + cfg["connect/endpoints"]:
        assert ep.startswith("tcp/127.0.0.1:"), ep
    if mode == "peer":
        assert cfg["listen/endpoints"]  # a peer without a listener hears nothing


def test_env_and_arguments_override(monkeypatch):
    s = BusSettings.from_env({"NAD_CONNECT": "tcp/10.0.0.5:7447, tcp/127.0.0.1:9"})
    assert s.connect == ("tcp/10.0.0.5:7447", "tcp/127.0.0.1:9")
    s = BusSettings.from_env({"NAD_CONNECT": "tcp/10.0.0.5:7447"}, connect=["tcp/127.0.0.1:1"])
    assert s.connect == ("tcp/127.0.0.1:1",)
    assert _cfg(s)["scouting/multicast/enabled"] is False


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"mode": "mesh"}, "mode"),
        ({"connect": ("127.0.0.1:7447",)}, "connect"),
        ({"listen": ("tcp/",)}, "listen"),
    ],
)
def test_bad_settings_name_the_field(kw, field):
    with pytest.raises(BusConfigError, match=f"^{field}:"):
        BusSettings(**kw)


# The bus floor benchmark is bare Zenoh by definition (no nad code on the path it measures); it
# builds its own loopback-only configs, which this test checks instead.
BARE_ZENOH = "bench/bus_floor.py"


def test_no_session_is_opened_outside_the_config_builder():
    """Code and tests open sessions only through services.runtime, which uses zenoh_config."""
    offenders = []
    for path in REPO.rglob("*.py"):
        if any(part in {"venv", ".venv", "build"} for part in path.parts):
            continue
        text = path.read_text(errors="replace")
        if path.relative_to(REPO).as_posix() == BARE_ZENOH:
            assert '"scouting/multicast/enabled", "false"' in text and "tcp/127.0.0.1:" in text
            continue
        for m in re.finditer(r"zenoh\.open\(([^)]*)\)", text):
            if path.relative_to(
                REPO
            ).as_posix() != "services/runtime/node.py" or "zenoh_config(" not in m.group(1):
                offenders.append(f"{path.relative_to(REPO)}: {m.group(0)}")
        if (
            re.search(r"zenoh\.Config\(\)", text)
            and path.relative_to(REPO).as_posix() != "services/runtime/config.py"
        ):
            offenders.append(f"{path.relative_to(REPO)}: a raw zenoh config")
    assert offenders == []


def test_the_shared_memory_pool_is_small_unless_a_config_file_sets_it(tmp_path):
    def pool(settings: BusSettings) -> int:
        return json.loads(
            zenoh_config(settings).get_json(
                "transport/shared_memory/transport_optimization/pool_size"
            )
        )

    assert (
        pool(BusSettings.for_mode("client")) == SHM_POOL_BYTES < 16 * 1024 * 1024
    )  # the library's 16 MiB
    own = tmp_path / "shm.json5"
    own.write_text('{ transport: { shared_memory: { enabled: true, mode: "init" } } }')
    assert pool(BusSettings.for_mode("client", zenoh_config_file=str(own))) == 16 * 1024 * 1024
