"""The MAVLink endpoint shared by the SITL and the autopilot.

One :class:`MavLink` wraps one pymavlink connection (``mavutil.mavlink_connection``) forced to
MAVLink 2 and the common dialect (:mod:`autopilot.wire.dialect`). It sends and receives through
pymavlink (framing, CRC and signing are pymavlink's) or, for the few messages of every control
period, through :class:`~autopilot.wire.codec.LeanCodec`, which gives the same bytes and
messages from pymavlink's own message classes, faster. It records every packet it sends and
every valid packet it receives in an optional :class:`~autopilot.wire.tlog_writer.TlogWriter`, and
counts traffic and bad data.
Receiving and parsing live in one place, :meth:`MavLink.recv` and its ``_parse``.

Endpoints are pymavlink device strings (:mod:`autopilot.wire.addresses`). Network endpoints
must be loopback unless ``allow_remote`` is set; a udpout socket to loopback is bound to
127.0.0.1 so nothing off the host can reach it. With ``udpin`` replies go to every address
heard from, as pymavlink does, until ``lock_peer`` pins one.

Signing (:mod:`autopilot.wire.signing`): with a key, outgoing packets are signed and incoming
packets that are unsigned, badly signed or replayed are dropped by pymavlink and counted in
``rejected_signature``, split by reason in ``rejected_unsigned``, ``rejected_bad_signature``
and ``rejected_replay`` of :meth:`MavLink.stats` (kept by ``link.signing_guard``).
SETUP_SIGNING is never written to a tlog.

Peer lock (``udpin`` only): pymavlink's udpin answers every address it ever heard from, so any
program that sends one datagram to our port receives our stream from then on (and our commands
reach it too). With ``lock_peer(msg) -> bool`` the first valid message that passes the test
(e.g. the flight controller's HEARTBEAT) pins the reply address to its sender; datagrams from
any other address are then dropped unparsed and counted in ``foreign`` (``link.peer_lock``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any

from autopilot.wire.addresses import LinkError, is_loopback, is_network, parse_endpoint
from autopilot.wire.codec import LeanCodec
from autopilot.wire.dialect import mavlink, mavutil
from autopilot.wire.peer import PeerLock
from autopilot.wire.signing import SigningGuard
from autopilot.wire.tlog_writer import TlogWriter
from autopilot.wire.waits import SpinWait, spin_seconds

__all__ = ["MavLink", "mavlink", "mavutil"]

_NO_LOG_IDS = frozenset({mavlink.MAVLINK_MSG_ID_SETUP_SIGNING})
_RECV_BATCH = 64  # datagrams read per recv() call at most


class MavLink:
    """One MAVLink 2 endpoint: send, receive, log, count.

    Parameters
    ----------
    endpoint : str
        pymavlink device string (see the module docstring).
    source_system, source_component : int
        Our MAVLink identity (SITL 1/1, autopilot 1/191).
    tlog : TlogWriter, optional
        Receives every packet sent and every valid packet received. Shared writers are fine.
    allow_remote : bool
        Permit non-loopback network addresses.
    signing_key : bytes, optional
        32-byte key: sign outgoing packets and drop unsigned/bad/replayed incoming ones.
    allow_unsigned : callable, optional
        ``allow_unsigned(msg_id) -> bool`` for unsigned packets accepted despite a key.
    name : str, optional
        Label for messages and summaries (default: the endpoint).
    lock_peer : callable, optional
        ``lock_peer(msg) -> bool`` on a ``udpin`` endpoint: the sender of the first message
        passing it becomes the only peer (see the module docstring).

    Raises
    ------
    LinkError
        Bad endpoint, a remote address without ``allow_remote``, a socket that cannot open.
    """

    def __init__(
        self,
        endpoint: str,
        source_system: int,
        source_component: int,
        *,
        tlog: TlogWriter | None = None,
        allow_remote: bool = False,
        signing_key: bytes | None = None,
        allow_unsigned: Callable[[int], bool] | None = None,
        name: str | None = None,
        lock_peer: Callable[[Any], bool] | None = None,
    ) -> None:
        self.endpoint = endpoint
        self.name = name or endpoint
        self.tlog = tlog
        self.packets_in = self.packets_out = self.bytes_in = self.bytes_out = 0
        self.bad_data = self.unknown = 0
        self.last_receive = 0.0  # time.monotonic() of the last valid packet
        self._pending: list[Any] = []  # received but not yet returned (recv_match)
        self.reads = 0  # recv() calls that read the socket: which read brought a message
        self._out = bytearray()  # packed packets waiting for flush()
        kind = _check_endpoint(endpoint, allow_remote)
        try:
            self.waits = SpinWait(spin_seconds())  # how wait() waits (autopilot.wire.waits)
        except ValueError as exc:
            raise LinkError(str(exc)) from None
        self._udp = kind.startswith("udp")
        self._server = kind == "udpin"  # we learn the peer from incoming datagrams
        try:
            self.conn = mavutil.mavlink_connection(
                endpoint, source_system=source_system, source_component=source_component,
                dialect="common", autoreconnect=False, robust_parsing=True)
        except (OSError, ValueError) as exc:
            raise LinkError(f"{endpoint}: cannot open ({exc})") from None
        if kind == "udpout" and is_loopback(parse_endpoint(endpoint)[1]):
            self.conn.port.bind(("127.0.0.1", 0))
        self.mav = self.conn.mav
        self.mav.robust_parsing = True
        self.codec = LeanCodec(self.mav)  # the hot messages; pymavlink for the rest
        self.signing_guard = SigningGuard(self.conn)
        self.peer_lock = PeerLock(self.conn, lock_peer)
        if signing_key is not None:
            self.signing_guard.setup(signing_key, allow_unsigned)

    def fileno(self) -> int:
        """Descriptor to wait on with ``select``."""
        return self.conn.fd if self.conn.fd is not None else self.conn.port.fileno()

    # -- sending ---------------------------------------------------------------------------

    def send(self, msg: Any) -> None:
        """Pack (sign), log and send one message (e.g. ``link.mav.attitude_encode(...)``) now."""
        self.queue(msg)
        self.flush()

    def queue(self, msg: Any) -> None:
        """Pack (sign) and log one message; it leaves with the next :meth:`flush`, in one UDP
        datagram with the others queued (as PX4 sends them: one wake-up for the receiver)."""
        buf = self.codec.pack(msg)  # pymavlink's framing, CRC and signature, or the same lean
        mav = self.mav
        mav.seq = (mav.seq + 1) % 256
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(buf)
        self._push(buf, msg.id not in _NO_LOG_IDS)

    def send_frame(self, frame: bytes) -> None:
        """Log and send a frame framed elsewhere: a flight controller's Lua script's."""
        self._push(frame, True)
        self.flush()

    def _push(self, buf: bytes, log: bool) -> None:
        self._out += buf
        self.packets_out += 1
        self.bytes_out += len(buf)
        if log and self.tlog is not None:
            self.tlog.write(buf)

    def record(self, msg: Any) -> None:
        """Log one message as if sent, unsent (it carries the next packet's sequence number)."""
        if self.tlog is not None and msg.id not in _NO_LOG_IDS:
            self.tlog.write(self.codec.pack(msg))

    def flush(self) -> None:
        """Send the queued packets (one datagram on UDP)."""
        if self._out:
            data = bytes(self._out)
            self._out.clear()
            try:
                self.conn.write(data)
            except OSError:
                pass  # peer gone: UDP semantics, the packet is lost

    # -- receiving -------------------------------------------------------------------------

    @property
    def has_pending(self) -> bool:
        """True when received messages are waiting to be returned by :meth:`recv`."""
        return bool(self._pending)

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for incoming data; True when some is ready."""
        if self._pending:
            return True
        return bool(self.waits.wait([self.fileno()], timeout))

    def recv(self, timeout: float = 0.0) -> list[Any]:
        """Receive every message that is waiting, waiting up to ``timeout`` s for the first.

        Bad data (bad CRC, bad signature, garbage) is counted and dropped, never returned.

        Parameters
        ----------
        timeout : float
            0 for a non-blocking poll.

        Returns
        -------
        list of pymavlink MAVLink_message
            In arrival order; empty when nothing valid arrived.
        """
        if timeout > 0.0 and not self._pending and not self.wait(timeout):
            return []
        out: list[Any] = self._pending
        self._pending = []
        self.reads += 1
        for _ in range(_RECV_BATCH):
            try:
                if self._server:
                    data, sender = self.conn.port.recvfrom(65535)
                else:
                    data, sender = self.conn.recv() if self._udp else self.conn.recv(4096), None
            except (OSError, ValueError):
                data = b""
            if not data:
                break
            if self._server:
                if not self.peer_lock.admits(sender):
                    continue
                n = len(out)
                self._parse(data, out)
                self.peer_lock.learn(sender, out[n:])
            else:
                self._parse(data, out)
        return out

    def _parse(self, data: bytes, out: list[Any]) -> None:
        try:
            msgs = self.codec.parse(data) if self._udp else self.mav.parse_buffer(data)
        except Exception:  # noqa: BLE001 - hostile bytes must never stop the link
            msgs = None
            self.bad_data += 1
            self.codec.reset_parser()
        if self._udp and self.mav.buf_len() > 0:
            # A UDP datagram holds whole packets: a truncated tail must not eat the next one.
            self.bad_data += 1
            self.codec.reset_parser()
        if not msgs:
            return
        now = None
        for m in msgs:
            mtype = m.get_type()
            if mtype == "BAD_DATA":
                if not self.signing_guard.note_bad_data(m):
                    self.bad_data += 1
                continue
            if mtype.startswith("UNKNOWN_"):
                self.unknown += 1
            buf = m.get_msgbuf()
            self.packets_in += 1
            self.bytes_in += len(buf)
            if self.tlog is not None and m.get_msgId() not in _NO_LOG_IDS:
                if now is None:
                    now = time.time()
                self.tlog.write(buf, now)
            out.append(m)
        self.last_receive = time.monotonic()

    def recv_match(
        self,
        types: str | Iterable[str] | None = None,
        timeout: float = 1.0,
        condition: Callable[[Any], bool] | None = None,
    ) -> Any | None:
        """First message of one of ``types`` (and passing ``condition``) within ``timeout`` s.

        Messages that do not match are consumed (but still logged and counted).
        """
        wanted = {types} if isinstance(types, str) else set(types) if types else None
        deadline = time.monotonic() + timeout
        while True:
            msgs = self.recv(max(0.0, deadline - time.monotonic()))
            for i, m in enumerate(msgs):
                if (wanted is None or m.get_type() in wanted) and (
                        condition is None or condition(m)):
                    self._pending = msgs[i + 1:]
                    return m
            if time.monotonic() >= deadline:
                return None

    # -- bookkeeping -----------------------------------------------------------------------

    def stats(self) -> dict[str, int]:
        """Counters: packets/bytes in and out, bad data, unknown ids, signature rejects by
        reason (unsigned = total - bad signature - replay), foreign datagrams."""
        return {"packets_in": self.packets_in, "packets_out": self.packets_out,
                "bytes_in": self.bytes_in, "bytes_out": self.bytes_out,
                "bad_data": self.bad_data, "unknown": self.unknown,
                "rejected_signature": self.signing_guard.rejected,
                "rejected_unsigned": self.signing_guard.unsigned,
                "rejected_bad_signature": self.signing_guard.bad_signature,
                "rejected_replay": self.signing_guard.replay, "foreign": self.peer_lock.foreign}

    def close(self) -> None:
        """Close the socket (the tlog belongs to the caller)."""
        try:
            self.conn.close()
        except OSError:
            pass


def _check_endpoint(endpoint: str, allow_remote: bool) -> str:
    """The kind of a usable endpoint (``""`` for serial devices and files).

    Raises
    ------
    LinkError
        A malformed network endpoint, or a remote one without ``allow_remote``.
    """
    if not is_network(endpoint):
        return ""
    kind, host, _ = parse_endpoint(endpoint)
    if not allow_remote and not is_loopback(host):
        raise LinkError(f"{endpoint}: {host} is not a loopback address; "
                        "pass the remote-binding flag to allow it")
    return kind
