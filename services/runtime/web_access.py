"""Who may use nad's web servers (the console, ``nad foxglove``): Host, Origin and a token.

A browser lets any web page send requests to 127.0.0.1, and DNS rebinding lets a page of
``evil.example`` reach it under its own name: its requests then carry ``Host: evil.example:PORT``.
So a request is served only when

- its ``Host`` names this machine's loopback (``127.0.0.1``, ``localhost``, ``[::1]``, any port),
  the address the server listens on, or a name given with ``--allow-host``;
- its ``Origin``, if it has one (browsers send it; other clients need not), is the server's own
  (scheme and host as in ``Host``) or one given with ``--allow-origin``;
- and, when the server listens beyond loopback (or a token was given), it carries the token:
  ``?token=...`` in the URL or an ``Authorization: Bearer ...`` header. Without one, listening
  beyond loopback is refused at start with a message saying how to give one.

Pure: the servers call :meth:`WebAccess.refusal` with the request's headers and query.
"""

from __future__ import annotations

import argparse
import hmac
import ipaddress
import os
import secrets
from dataclasses import dataclass
from urllib.parse import parse_qs, urlsplit

TOKEN_ENV = "NAD_WEB_TOKEN"
LOOPBACK_HOSTS = frozenset({"127.0.0.1", "localhost", "::1"})


class WebAccessError(ValueError):
    """A web server's access settings that cannot be used (exit 2)."""


def is_loopback(host: str) -> bool:
    if host.lower().rstrip(".") == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:  # a name: it may resolve to anything
        return False


def host_name(host_header: str) -> str:
    """``Host`` without its port, lower case: ``[::1]:8080`` -> ``::1``, ``Local:80`` -> ``local``."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1 : h.find("]")] if "]" in h else h
    name, _, port = h.rpartition(":")
    return (name if name and port.isdigit() else h).rstrip(".")


@dataclass(frozen=True)
class WebAccess:
    """Who may reach a web server: the Host names and Origins it accepts and an optional access
    token."""

    hosts: frozenset[str] = LOOPBACK_HOSTS
    origins: frozenset[str] = frozenset()
    token: str | None = None

    @classmethod
    def for_server(
        cls,
        listen: str,
        allow_hosts: list[str] | None = None,
        allow_origins: list[str] | None = None,
        token: str | None = None,
        flag: str = "--listen",
    ) -> WebAccess:
        """The rules of a server listening on ``listen``; WebAccessError when it serves beyond
        loopback without a token. token None: the environment's NAD_WEB_TOKEN, if set."""
        token = token if token is not None else os.environ.get(TOKEN_ENV) or None
        if token is not None and len(token) < 16:
            raise WebAccessError(
                "--token: at least 16 characters (e.g. " + secrets.token_urlsafe(18) + ")"
            )
        if not is_loopback(listen) and token is None:
            raise WebAccessError(
                f"{flag} {listen} serves beyond this machine: anyone who reaches it could watch the "
                f"robot{' and set its goals' if flag == '--listen' else ''}, so it needs a token. "
                f"Give --token TOKEN (or set {TOKEN_ENV}), e.g. --token {secrets.token_urlsafe(18)}, "
                "and open the URL it prints; also --allow-host NAME for each name you reach it by"
            )
        hosts = set(LOOPBACK_HOSTS)
        if listen not in ("0.0.0.0", "::", ""):
            hosts.add(
                host_name(listen if ":" not in listen.strip("[]") else f"[{listen.strip('[]')}]")
            )
        for name in allow_hosts or []:
            if not name.strip() or "/" in name:
                raise WebAccessError(
                    f"--allow-host {name!r}: a host name or address, without a scheme"
                )
            hosts.add(host_name(name))
        origins = set()
        for origin in allow_origins or []:
            parts = urlsplit(origin)
            if not parts.scheme or parts.path not in ("", "/") or parts.query:
                raise WebAccessError(
                    f"--allow-origin {origin!r}: scheme://host[:port], e.g. "
                    "https://app.foxglove.dev"
                )
            origins.add(f"{parts.scheme}://{parts.netloc}".lower())
        return cls(frozenset(hosts), frozenset(origins), token)

    def refusal(self, headers: dict[str, str], query: str = "") -> tuple[int, str] | None:
        """(HTTP status, reason) to refuse a request with, or None to serve it.
        headers: lower-case names; query: the URL's query string."""
        host = headers.get("host", "")
        if not host:
            return 400, "no Host header"
        if host_name(host) not in self.hosts:
            return 403, (
                f"Host {host[:80]!r} is not this server's (allowed: "
                f"{', '.join(sorted(self.hosts))}; more with --allow-host NAME)"
            )
        origin = headers.get("origin")
        if origin is not None and not self._origin_ok(origin, host):
            return 403, (
                f"Origin {origin[:80]!r} is another site's; only the server's own page "
                "may connect (more with --allow-origin)"
            )
        if self.token is not None:
            given = _query_token(query) or _bearer(headers.get("authorization", ""))
            if given is None:
                return 401, (
                    "this server needs its token: open the URL it printed "
                    "(…/?token=…) or send 'Authorization: Bearer TOKEN'"
                )
            if not hmac.compare_digest(given.encode(), self.token.encode()):
                return 401, "wrong token"
        return None

    def _origin_ok(self, origin: str, host: str) -> bool:
        origin = origin.strip().lower()
        if origin in self.origins:
            return True
        parts = urlsplit(origin)
        return parts.scheme in ("http", "https") and parts.netloc == host.strip().lower()

    def url_suffix(self) -> str:
        """What a printed URL needs for this server to accept it."""
        return f"?token={self.token}" if self.token else ""


def _query_token(query: str) -> str | None:
    values = parse_qs(query).get("token")
    return values[0] if values else None


def _bearer(value: str) -> str | None:
    scheme, _, token = value.partition(" ")
    return token.strip() or None if scheme.lower() == "bearer" else None


def add_arguments(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    origins_help: str = "",
    listen_flag: str = "--listen",
) -> None:
    parser.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="also accept requests naming this host (repeatable; default: "
        f"127.0.0.1, localhost, [::1] and the {listen_flag} address)",
    )
    parser.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="also accept browser pages from this origin, scheme://host[:port] "
        "(repeatable)" + origins_help,
    )
    parser.add_argument(
        "--token",
        default=None,
        help=f"require this token (?token=... or Authorization: Bearer); needed to "
        f"listen beyond loopback (default: env {TOKEN_ENV}, which other users "
        "cannot read off the command line)",
    )
