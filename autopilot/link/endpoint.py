"""The MAVLink endpoint shared by the SITL and the autopilot.

One :class:`MavLink` wraps one pymavlink connection (``mavutil.mavlink_connection``) forced to
MAVLink 2 and the common dialect. It sends and receives through pymavlink only (framing, CRC
and signing are pymavlink's), records every packet it sends and every valid packet it receives
in an optional :class:`~autopilot.link.tlog.TlogWriter`, and counts traffic and bad data.

Endpoints are pymavlink device strings: ``udpin:HOST:PORT`` (listen; replies go to every
address heard from, as pymavlink does, until ``lock_peer`` pins one), ``udpout:HOST:PORT``
(send to HOST:PORT; replies come back to our ephemeral port), ``tcp:HOST:PORT``,
``tcpin:HOST:PORT``, or a serial device ``/dev/ttyACM0[,BAUD]``.
Network endpoints must be loopback unless ``allow_remote`` is set; a udpout socket to
loopback is bound to 127.0.0.1 so nothing off the host can reach it.

Signing (MAVLink 2, pymavlink ``setup_signing``): a key file holds either exactly 32 raw
bytes, or a passphrase that is hashed with SHA-256 as MAVProxy's ``signing setup`` does.
With a key, outgoing packets are signed and incoming packets that are unsigned (unless
``allow_unsigned`` accepts their message id), badly signed or replayed (timestamp not newer
than the last one of that stream) are dropped by pymavlink and counted in ``rejected_signature``,
split by reason in ``rejected_unsigned``, ``rejected_bad_signature`` and ``rejected_replay``.
pymavlink stores a signed packet's timestamp before it checks the signature, so one forged
packet with a far-future timestamp would lock the real sender out; the link undoes that
update when the signature is wrong. SETUP_SIGNING is never written to a tlog.

Peer lock (``udpin`` only): pymavlink's udpin answers every address it ever heard from, so any
program that sends one datagram to our port receives our stream from then on (and our commands
reach it too). With ``lock_peer(msg) -> bool`` the first valid message that passes the test
(e.g. the flight controller's HEARTBEAT) pins the reply address to its sender; datagrams from
any other address are then dropped unparsed and counted in ``foreign``.
"""

from __future__ import annotations

import hashlib
import ipaddress
import os
import select
import socket
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

os.environ["MAVLINK20"] = "1"
os.environ.setdefault("MAVLINK_DIALECT", "common")

from pymavlink import mavutil  # noqa: E402 - must follow MAVLINK20

from autopilot.link.tlog import TlogWriter

mavutil.set_dialect("common")
mavlink: Any = mavutil.mavlink
"""The pymavlink MAVLink 2 common dialect module (message classes and enums)."""

if float(mavlink.WIRE_PROTOCOL_VERSION) != 2.0:  # pragma: no cover - env misconfigured
    raise ImportError("pymavlink did not load the MAVLink 2 common dialect")

_NETWORK_KINDS = ("udpin", "udpout", "udp", "tcp", "tcpin", "udpbcast")
_NO_LOG_IDS = frozenset({mavlink.MAVLINK_MSG_ID_SETUP_SIGNING})
_RECV_BATCH = 64  # datagrams read per recv() call at most
_NEW_STREAM_SLACK = 6_000_000  # 10 us units: a new signed stream may lag us 1 min (pymavlink)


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
    if len(parts) != 3 or parts[0] not in _NETWORK_KINDS:
        raise LinkError(f"{endpoint!r}: expected one of {', '.join(_NETWORK_KINDS)} "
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
    return endpoint.split(":", 1)[0] in _NETWORK_KINDS


def is_loopback(host: str) -> bool:
    """True when ``host`` names this machine only (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def load_signing_key(path: str | Path) -> bytes:
    """Read a MAVLink 2 signing key file.

    Parameters
    ----------
    path : str or Path
        A file of exactly 32 bytes (the raw key) or a text passphrase (hashed with SHA-256,
        surrounding whitespace stripped, as MAVProxy's ``signing setup PASSPHRASE``).

    Returns
    -------
    bytes
        The 32-byte secret key.

    Raises
    ------
    LinkError
        Unreadable or empty file.
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise LinkError(f"{path}: cannot read signing key ({exc.strerror})") from None
    if len(data) == 32:
        return data
    phrase = data.strip()
    if not phrase:
        raise LinkError(f"{path}: signing key file is empty")
    return hashlib.sha256(phrase).digest()


def key_file_exposed(path: str | Path) -> bool:
    """True when a key file is readable or writable by group or others (POSIX permissions)."""
    try:
        return bool(Path(path).stat().st_mode & 0o077)
    except OSError:
        return False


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
        Bad endpoint, or a remote address without ``allow_remote``, or the socket cannot be
        opened (e.g. port in use).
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
        self.packets_in = 0
        self.packets_out = 0
        self.bytes_in = 0
        self.bytes_out = 0
        self.bad_data = 0
        self.unknown = 0
        self.rejected_signature = 0
        self.rejected_unsigned = 0
        self.rejected_bad_signature = 0
        self.rejected_replay = 0
        self.foreign = 0  # datagrams from other addresses than the locked peer
        self.peer: tuple[str, int] | None = None  # locked udpin peer address
        self._lock_peer = lock_peer
        self.last_receive = 0.0  # time.monotonic() of the last valid packet
        self._pending: list[Any] = []  # received but not yet returned (recv_match)
        self._out = bytearray()  # packed packets waiting for flush()
        self._udp = False
        self._server = False  # udpin: we learn the peer from incoming datagrams
        if is_network(endpoint):
            kind, host, _ = parse_endpoint(endpoint)
            if not allow_remote and not is_loopback(host):
                raise LinkError(f"{endpoint}: {host} is not a loopback address; "
                                "pass the remote-binding flag to allow it")
            self._udp = kind.startswith("udp")
            self._server = kind == "udpin"
        try:
            self.conn = mavutil.mavlink_connection(
                endpoint, source_system=source_system, source_component=source_component,
                dialect="common", autoreconnect=False, robust_parsing=True)
        except (OSError, ValueError) as exc:
            raise LinkError(f"{endpoint}: cannot open ({exc})") from None
        if self._udp and endpoint.startswith("udpout:") and is_loopback(
                parse_endpoint(endpoint)[1]):
            self.conn.port.bind(("127.0.0.1", 0))
        self.mav = self.conn.mav
        self.mav.robust_parsing = True
        self._check_signature = self.mav.check_signature
        self.mav.check_signature = self._checked_signature
        if signing_key is not None:
            self.setup_signing(signing_key, allow_unsigned)

    # -- configuration -------------------------------------------------------------------

    def setup_signing(self, key: bytes, allow_unsigned: Callable[[int], bool] | None = None,
                      link_id: int = 0) -> None:
        """Enable MAVLink 2 signing with a 32-byte key (pymavlink ``setup_signing``)."""
        if len(key) != 32:
            raise LinkError("signing key must be 32 bytes")
        callback = None
        if allow_unsigned is not None:
            def callback(_mav: Any, msg_id: int) -> bool:
                return bool(allow_unsigned(msg_id))
        self.conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=callback,
                                link_id=link_id)

    def _checked_signature(self, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        """pymavlink's signature check, counted by reason, without trusting a forged timestamp."""
        stamps = self.mav.signing.stream_timestamps
        stream = (msgbuf[-13], src_system, src_component)
        before = stamps.get(stream)
        stamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        ours = self.mav.signing.timestamp
        ok = bool(self._check_signature(msgbuf, src_system, src_component))
        if not ok:
            if before is None:
                stamps.pop(stream, None)
            else:
                stamps[stream] = before
            accept = self.mav.signing.allow_unsigned_callback
            msg_id = msgbuf[7] | msgbuf[8] << 8 | msgbuf[9] << 16
            if accept is not None and accept(self.mav, msg_id):
                return ok  # taken as an unsigned packet: not a rejection
            if stamp <= (before if before is not None else ours - _NEW_STREAM_SLACK):
                self.rejected_replay += 1  # old timestamp (pymavlink: 1 min for new streams)
            else:
                self.rejected_bad_signature += 1
        return ok

    @property
    def signing(self) -> bool:
        """True when a signing key is set."""
        return self.mav.signing.secret_key is not None

    def fileno(self) -> int:
        """Descriptor to wait on with ``select``."""
        return self.conn.fd if self.conn.fd is not None else self.conn.port.fileno()

    # -- sending ---------------------------------------------------------------------------

    def send(self, msg: Any) -> None:
        """Pack (sign) and send one message now, and log it.

        Parameters
        ----------
        msg : pymavlink MAVLink_message
            E.g. ``link.mav.attitude_encode(...)``.
        """
        self.queue(msg)
        self.flush()

    def queue(self, msg: Any) -> None:
        """Pack (sign) and log one message; it leaves with the next :meth:`flush`.

        Messages queued together go out in one UDP datagram, as PX4 sends them: one wake-up
        and one system call for the receiver instead of one per message.
        """
        buf = msg.pack(self.mav)  # pymavlink framing, CRC and signature
        mav = self.mav
        mav.seq = (mav.seq + 1) % 256
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(buf)
        self._out += buf
        self.packets_out += 1
        self.bytes_out += len(buf)
        if self.tlog is not None and msg.id not in _NO_LOG_IDS:
            self.tlog.write(buf)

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
        try:
            ready, _, _ = select.select([self.fileno()], [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return False
        return bool(ready)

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
                if self.peer is not None and sender != self.peer:
                    self.foreign += 1
                    continue
                n = len(out)
                self._parse(data, out)
                self._learn_peer(sender, out[n:])
            else:
                self._parse(data, out)
        return out

    def _learn_peer(self, sender: tuple[str, int], msgs: list[Any]) -> None:
        """udpin: remember who we talk to; pin it once ``lock_peer`` accepts a message."""
        if not msgs:
            return  # nothing valid came from there: not a peer
        conn = self.conn
        if self._lock_peer is not None and any(self._lock_peer(m) for m in msgs):
            self.peer = sender
            conn.clients = {sender}
        else:
            conn.clients.add(sender)
        conn.clients_last_alive[sender] = time.time()
        conn.last_address = sender

    def _parse(self, data: bytes, out: list[Any]) -> None:
        try:
            msgs = self.mav.parse_buffer(data)
        except Exception:  # noqa: BLE001 - hostile bytes must never stop the link
            msgs = None
            self.bad_data += 1
            self._reset_parser()
        if self._udp and self.mav.buf_len() > 0:
            # A UDP datagram holds whole packets: a truncated tail must not eat the next one.
            self.bad_data += 1
            self._reset_parser()
        if not msgs:
            return
        now = None
        for m in msgs:
            mtype = m.get_type()
            if mtype == "BAD_DATA":
                if "signature" in getattr(m, "reason", ""):
                    self.rejected_signature += 1
                else:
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

    def _reset_parser(self) -> None:
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink.HEADER_LEN_V1 + 2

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
        self.rejected_unsigned = max(0, self.rejected_signature - self.rejected_bad_signature
                                     - self.rejected_replay)
        return {"packets_in": self.packets_in, "packets_out": self.packets_out,
                "bytes_in": self.bytes_in, "bytes_out": self.bytes_out,
                "bad_data": self.bad_data, "unknown": self.unknown,
                "rejected_signature": self.rejected_signature,
                "rejected_unsigned": self.rejected_unsigned,
                "rejected_bad_signature": self.rejected_bad_signature,
                "rejected_replay": self.rejected_replay, "foreign": self.foreign}

    def close(self) -> None:
        """Close the socket (the tlog belongs to the caller)."""
        try:
            self.conn.close()
        except OSError:
            pass


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that was free a moment ago (for tests and child processes)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])
