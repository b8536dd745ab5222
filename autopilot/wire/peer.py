"""The udpin peer lock: whom a listening link answers.

pymavlink's udpin answers every address it ever heard from, so any program that sends one
datagram to our port receives our stream from then on (and our commands reach it too).
:class:`PeerLock` keeps pymavlink's reply list up to date as pymavlink would, and pins it to the
sender of the first valid message that passes a test (e.g. the flight controller's HEARTBEAT);
datagrams from any other address are then dropped unparsed and counted in ``foreign``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


class PeerLock:
    """The reply address of one ``udpin`` connection.

    Parameters
    ----------
    conn : pymavlink mavudp
        The listening connection; its ``clients`` set is where pymavlink sends to.
    accept : callable, optional
        ``accept(msg) -> bool``: the sender of the first message passing it becomes the only
        peer. None: answer every sender, as pymavlink does.
    """

    def __init__(self, conn: Any, accept: Callable[[Any], bool] | None = None) -> None:
        self.conn = conn
        self.accept = accept
        self.peer: tuple[str, int] | None = None  # the pinned address
        self.foreign = 0  # datagrams from other addresses than the pinned peer

    def admits(self, sender: tuple[str, int]) -> bool:
        """False (and counted) for a datagram from another address than the pinned peer."""
        if self.peer is not None and sender != self.peer:
            self.foreign += 1
            return False
        return True

    def learn(self, sender: tuple[str, int], msgs: list[Any]) -> None:
        """Remember who sent ``msgs`` (valid messages); pin it once ``accept`` takes one."""
        if not msgs:
            return  # nothing valid came from there: not a peer
        conn = self.conn
        if self.accept is not None and any(self.accept(m) for m in msgs):
            self.peer = sender
            conn.clients = {sender}
        else:
            conn.clients.add(sender)
        conn.clients_last_alive[sender] = time.time()
        conn.last_address = sender
