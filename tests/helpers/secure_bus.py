"""A secure bus folder for tests: `nad secure-bus` configs and certificates made at test time
(trustme: a throwaway CA, nothing secret is ever committed)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import trustme

from nad.tools.security.bus_acl import users
from nad.tools.security.secure_bus import SECRET_MODE, user_cert_files, write_secure_bus
from tests.helpers.procs import ProcessGroup, free_port, wait_listening


def make_secure_dir(
    out: Path,
    port: int,
    mtls: bool = True,
    robots: tuple[str, ...] = (),
    grants: dict[str, list[str]] | None = None,
) -> Path:
    """Configs for a TLS router on 127.0.0.1:``port`` with users and access control, a CA, the
    router's certificate for 127.0.0.1 and (``mtls``) a client certificate per user, its common
    name the user's name."""
    endpoint = f"tls/127.0.0.1:{port}"
    write_secure_bus(
        out, connect=endpoint, listen=endpoint, mtls=mtls, robots=robots, grants=grants
    )
    ca = trustme.CA()
    ca.cert_pem.write_to_path(out / "ca.pem")
    router = ca.issue_cert("localhost", "127.0.0.1")
    _private(router.private_key_pem, out / "router-key.pem")
    router.cert_chain_pems[0].write_to_path(out / "router.pem")
    for user in users(robots) if mtls else ():
        cert, key = user_cert_files(user)
        client = ca.issue_cert(user, common_name=user)
        _private(client.private_key_pem, out / key)
        client.cert_chain_pems[0].write_to_path(out / cert)
    return out


def _private(blob, path: Path) -> None:
    blob.write_to_path(path)
    path.chmod(SECRET_MODE)


def start_router(group: ProcessGroup, folder: Path, port: int) -> None:
    """The TLS router of the secure folder ``folder`` (made for ``port``) in ``group``, listening."""
    group.service(
        "router", "--zenoh-config", str(folder / "router.json5"), "--log-level", "warning"
    )
    wait_listening(port)


@contextlib.contextmanager
def secure_router(
    base: Path, grants: dict[str, list[str]] | None = None
) -> Iterator[tuple[Path, int, ProcessGroup]]:
    """A running TLS router with users and access control on a free loopback port: (folder of
    configs, port, the process group it runs in, for the test's own processes too); every
    process of the group is stopped on exit."""
    port = free_port()
    folder = make_secure_dir(base / "secure", port, grants=grants)
    group = ProcessGroup(base)
    try:
        start_router(group, folder, port)
        yield folder, port, group
    finally:
        group.stop_all()
