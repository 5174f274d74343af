"""Addresses of the live loop: ``udp:HOST:PORT`` specs, and the loopback rule.

By default every socket of the live loop (its input, its setpoints, its status) stays
on this machine: :func:`check_loopback` refuses any other host unless the user asked
(``--allow-remote``).
"""

from __future__ import annotations

import ipaddress
import socket

from ..errors import InputError

__all__ = ["check_loopback", "parse_udp"]


def check_loopback(host: str, where: str, allow_remote: bool = False, verb="listens") -> None:
    """Refuse a ``host`` beyond this machine unless ``allow_remote`` (one-line InputError).

    ``where`` is the option as typed (``--source udp:0.0.0.0:9000``), ``verb`` what it
    does there ("listens", "sends"). A name is resolved; it passes only if every
    address it has is a loopback address.
    """
    if allow_remote:
        return
    try:
        addresses = [ipaddress.ip_address(host)]
    except ValueError:
        try:
            infos = socket.getaddrinfo(host, None, type=socket.SOCK_DGRAM)
        except (OSError, UnicodeError):
            raise InputError(f"{where}: cannot resolve host {host!r}; give an address") from None
        addresses = [ipaddress.ip_address(i[4][0].split("%")[0]) for i in infos]
    if not all(a.is_loopback for a in addresses):
        raise InputError(
            f"{where}: {verb} beyond this machine; give a loopback address (127.0.0.1) "
            "or pass --allow-remote (and a --key-file to authenticate)"
        )


def parse_udp(spec: str, where: str, *, port_zero: bool = True) -> tuple[str, int]:
    """``"udp:HOST:PORT"`` -> (host, port); IPv6 as ``udp:[::1]:9000``.

    ``where`` names the option as typed for the one-line InputError; ``port_zero``:
    whether port 0 (an ephemeral port, for a listener) is allowed.
    """
    rest = spec[4:] if spec.startswith("udp:") else spec
    host, sep, port_text = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    lo = 0 if port_zero else 1
    if not sep or not host:
        raise InputError(f"{where}: give udp:HOST:PORT, e.g. udp:127.0.0.1:9000")
    if not (port_text.isdigit() and lo <= int(port_text) <= 65535):
        raise InputError(
            f"{where}: the port {port_text!r} is not a whole number {lo}-65535; give "
            "udp:HOST:PORT, e.g. udp:127.0.0.1:9000"
        )
    return host, int(port_text)
