"""Endpoint strings and addresses: what a link may be opened on.

Endpoints are pymavlink device strings: ``udpin:HOST:PORT`` (listen), ``udpout:HOST:PORT``
(send to HOST:PORT), ``tcp:HOST:PORT``, ``tcpin:HOST:PORT``, or a serial device
``/dev/ttyACM0[,BAUD]``. Network endpoints must name this machine unless the user allows remote
addresses, so :func:`is_loopback` is the check every opener shares. :class:`LinkError` is the
one error of the link package for input a user can fix (endpoint strings, key files).
"""

from __future__ import annotations

import ipaddress
import socket

NETWORK_KINDS = ("udpin", "udpout", "udp", "tcp", "tcpin", "udpbcast")


class LinkError(ValueError):
    """An endpoint string or key file that cannot be used."""


def parse_endpoint(endpoint: str) -> tuple[str, str, int]:
    """Split a network endpoint into ``(kind, host, port)``.

    Parameters
    ----------
    endpoint : str
        ``udpin:127.0.0.1:14540`` and the like.

    Returns
    -------
    tuple of (str, str, int)

    Raises
    ------
    LinkError
        Not a ``kind:host:port`` network endpoint.
    """
    parts = endpoint.split(":")
    if len(parts) != 3 or parts[0] not in NETWORK_KINDS:
        raise LinkError(f"{endpoint!r}: expected one of {', '.join(NETWORK_KINDS)} "
                        "as KIND:HOST:PORT")
    kind, host, port_text = parts
    try:
        port = int(port_text)
    except ValueError:
        raise LinkError(f"{endpoint!r}: port must be a number") from None
    if not 0 <= port <= 65535:
        raise LinkError(f"{endpoint!r}: port must be 0..65535")
    return kind, host, port


def is_network(endpoint: str) -> bool:
    """True for udp/tcp endpoints (False for serial devices and files)."""
    return endpoint.split(":", 1)[0] in NETWORK_KINDS


def is_loopback(host: str) -> bool:
    """True when ``host`` names this machine only (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free a moment ago (for tests and child processes)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])
