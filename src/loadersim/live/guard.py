"""Who may talk to the live loop's servers: the Host, Origin and token checks.

Every HTTP request and WebSocket handshake of the dashboard and the status server
passes :meth:`RequestGuard.check` first (docs/live.md, "Security"):

* ``Host`` must name the server itself: the address it is bound to (any IP literal
  when bound to a wildcard address), or ``localhost``, with the server's port. A web
  page reached under another name (DNS rebinding: ``evil.example`` resolving to
  127.0.0.1) is refused.
* ``Origin``, when the request has one (browsers send it on every WebSocket handshake
  and on cross-site requests), must be the server's own origin, ``http://`` + an allowed
  Host, or one given explicitly (``--allow-origin``). A tab on another site is refused.
* A route that can move the platform (the dashboard's page and its sockets) needs the
  run's token, ``?token=...``, compared in constant time (:func:`hmac.compare_digest`).

Refusals are HTTP 403 and counted by reason (:attr:`RequestGuard.refused`). The token
is never logged nor put in a summary; :func:`new_token` makes one per run.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from ..errors import InputError

__all__ = ["REFUSALS", "RequestGuard", "new_token", "read_token_file"]

#: Why a request was refused, the keys of :attr:`RequestGuard.refused`: a foreign
#: ``Host``, a foreign ``Origin``, no or a wrong token, the server full (HTTP 503), a
#: method other than GET and HEAD (405).
REFUSALS = ("host", "origin", "token", "full", "method")
#: Bytes of randomness in a token made by :func:`new_token` (192 bits).
TOKEN_BYTES = 24


def new_token() -> str:
    """A fresh random token (URL-safe text, :data:`TOKEN_BYTES` random bytes)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def read_token_file(path, option: str = "--token-file") -> str | None:
    """The token in a file (its text, stripped), or None without a path.

    Refused in one line naming ``option``: an unreadable file, an empty one, or one
    whose token is shorter than 16 characters or not URL-safe (letters, digits, ``-``,
    ``_``, ``.`` and ``~``: it goes into a URL as it is).

    Parameters
    ----------
    path : path-like or None
        The token file (``--token-file``).
    option : str
        The option, for the message.

    Returns
    -------
    str or None
    """
    if path is None:
        return None
    try:
        token = Path(path).read_text("utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{option} {path}: cannot read it ({exc})") from None
    ok = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.~")
    if len(token) < 16 or not set(token) <= ok:
        raise InputError(
            f"{option} {path}: give a token of at least 16 URL-safe characters (letters, "
            "digits, - _ . ~), e.g. python -c 'import secrets; print(secrets.token_urlsafe())'"
        )
    return token


def _ip(text: str):
    try:
        return ipaddress.ip_address(text.strip("[]"))
    except ValueError:
        return None


class RequestGuard:
    """The Host, Origin and token checks of one server (see the module's notes).

    Parameters
    ----------
    host : str
        The address the server is bound to (``127.0.0.1``, ``::1``, ``0.0.0.0`` ...).
    port : int
        The port it listens on (the real one, after binding).
    token : str, optional
        The run's token; None: no route needs one (the status server).
    origins : sequence of str
        Origins allowed besides the server's own (``--allow-origin``), as
        ``scheme://host[:port]``.

    Attributes
    ----------
    refused : dict of str to int
        Requests refused, per reason of :data:`REFUSALS`.
    """

    def __init__(self, host: str, port: int, token: str | None = None, origins=()) -> None:
        self.port = int(port)
        self.token = token
        bound = _ip(host)
        self._any_ip = bound is not None and bound.is_unspecified
        self._hosts = {"localhost", host.strip("[]").lower()}
        if bound is not None:
            self._hosts.add(bound.compressed)
        self._origins = {o.rstrip("/").lower() for o in origins}
        self.refused = dict.fromkeys(REFUSALS, 0)

    def host_ok(self, value: str | None) -> bool:
        """Whether a ``Host`` header names this server (name or address, and its port)."""
        if not value:
            return False
        name, port = self._split(value.strip().lower())
        if (80 if port is None else port) != self.port:  # no port: HTTP's default
            return False
        ip = _ip(name)
        if ip is not None:
            return self._any_ip or ip.compressed in self._hosts
        return name in self._hosts

    def origin_ok(self, value: str | None) -> bool:
        """Whether an ``Origin`` header is this server's own origin or an allowed one
        (absent: True; ``null``, from a sandboxed frame or a file, is refused)."""
        if value is None:
            return True
        value = value.strip().rstrip("/").lower()
        if value in self._origins:
            return True
        scheme, _, rest = value.partition("://")
        return scheme == "http" and self.host_ok(rest)

    def token_ok(self, path: str) -> bool:
        """Whether the request's ``?token=`` is the run's (constant-time comparison)."""
        if self.token is None:
            return True
        given = parse_qs(urlsplit(path).query).get("token", [""])[-1]
        return hmac.compare_digest(given.encode(), self.token.encode())

    def check(self, method: str, path: str, headers, *, needs_token: bool) -> tuple | None:
        """None if the request may go on, else ``(status, reason, text)``, counted.

        ``headers`` is a mapping with ``get`` (case-insensitive, as HTTP's).
        """
        if method not in ("GET", "HEAD"):
            return self._refuse(405, "method", "GET or HEAD only")
        if not self.host_ok(headers.get("Host")):
            return self._refuse(403, "host", "this server answers to its own address only")
        if not self.origin_ok(headers.get("Origin")):
            return self._refuse(403, "origin", "pages of other sites may not use this server")
        if needs_token and not self.token_ok(path):
            return self._refuse(403, "token", "open the URL with the token that the run printed")
        return None

    def full(self) -> tuple:
        """The answer when the server has no room for another connection (counted)."""
        return self._refuse(503, "full", "too many connections; close another page first")

    def _refuse(self, status: int, reason: str, text: str) -> tuple:
        self.refused[reason] += 1
        return status, reason, text + "\n"

    @staticmethod
    def _split(value: str) -> tuple[str, int | None]:
        """``host[:port]`` (IPv6 in brackets) -> (host, port or None)."""
        if value.startswith("["):
            name, _, rest = value[1:].partition("]")
            port = rest[1:] if rest.startswith(":") else ""
        else:
            name, _, port = value.partition(":")
        return name, int(port) if port.isdigit() else None
