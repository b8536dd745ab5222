"""``dualduct proxy``: a UDP fault proxy between two MAVLink peers.

It forwards datagrams both ways with plain sockets and never parses them, so it works for any
protocol and any MAVLink dialect, signed or not. The *near* side is the peer that sends first
(a flight controller that streams to a fixed port, such as PX4 SITL to 14540, or our SITL);
the proxy listens for it on ``--listen`` and answers whoever sent last, like a pymavlink
``udpin``. The *far* side is the address given by ``--to`` (e.g. the autopilot's
``udpin``); the proxy sends to it from an ephemeral port and relays its answers back::

    SITL --udpout--> [--listen  proxy  ephemeral] --> --to (autopilot udpin)

Faults, drawn per datagram and per direction from seeded generators:

* ``loss``: probability that a datagram is dropped;
* ``delay_ms`` + ``jitter_ms``: each datagram leaves ``delay + U(0, jitter)`` ms after it
  arrived (so jitter alone reorders datagrams that are closer than the jitter);
* ``duplicate``: probability that a datagram is sent twice (the copy with its own delay);
* ``reorder``: probability that a datagram is held back and sent right after the next one
  of the same direction (at most ``REORDER_HOLD_S`` later when no other datagram comes);
* ``blackouts``: windows ``(start_s, length_s)``, seconds after the first datagram the proxy
  saw, in which everything is dropped in both directions. Against a real-time SITL this
  clock is the SITL's simulation time; in lockstep simulation time runs faster.
"""

from __future__ import annotations

import argparse
import heapq
import json
import math
import random
import select
import signal
import socket
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from autopilot.config import flag_number
from autopilot.wire.addresses import LinkError, is_loopback, parse_endpoint

REORDER_HOLD_S = 0.05  # s, longest a held-back datagram waits for one to overtake it
_MAX_DATAGRAM = 65535
DIRECTIONS = ("to_far", "to_near")


@dataclass(frozen=True)
class LinkFaults:
    """What the proxy does to the datagrams it forwards."""

    loss: float = 0.0  # probability of dropping a datagram
    delay_ms: float = 0.0  # ms, fixed one-way delay
    jitter_ms: float = 0.0  # ms, extra delay uniform in [0, jitter]
    duplicate: float = 0.0  # probability of sending a datagram twice
    reorder: float = 0.0  # probability of holding a datagram behind the next one
    blackouts: tuple[tuple[float, float], ...] = ()  # (start_s, length_s) after first datagram

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must lie within 0..1, got {value}")
        for name in ("delay_ms", "jitter_ms"):
            value = getattr(self, name)
            if not 0.0 <= value <= 60000.0:
                raise ValueError(f"{name} must lie within 0..60000 ms, got {value}")
        for start, length in self.blackouts:
            if start < 0 or length <= 0:
                raise ValueError(f"blackout {start}:{length}: need START >= 0 and LEN > 0")

    @property
    def active(self) -> bool:
        """True when any fault is set (a proxy without faults is a plain relay)."""
        return bool(self.loss or self.delay_ms or self.jitter_ms or self.duplicate
                    or self.reorder or self.blackouts)

    def blacked_out(self, t: float) -> bool:
        """True inside a blackout window, ``t`` seconds after the first datagram."""
        return any(start <= t < start + length for start, length in self.blackouts)


@dataclass
class DirectionStats:
    """Counters of one direction."""

    received: int = 0  # datagrams that arrived at the proxy
    sent: int = 0  # datagrams that left it (copies included)
    lost: int = 0  # dropped by ``loss``
    blacked_out: int = 0  # dropped inside a blackout
    duplicated: int = 0
    reordered: int = 0
    delay_ms_max: float = 0.0  # largest delay applied
    delay_ms_sum: float = 0.0  # for the mean


@dataclass(order=True)
class _Pending:
    due: float
    seq: int
    direction: str = field(compare=False)
    data: bytes = field(compare=False)


def parse_address(text: str, what: str) -> tuple[str, int]:
    """``HOST:PORT`` or a pymavlink-style ``udpin:HOST:PORT`` -> ``(host, port)``."""
    parts = text.split(":")
    if len(parts) == 2:
        text = "udp:" + text
    try:
        _, host, port = parse_endpoint(text)
    except LinkError as exc:
        raise LinkError(f"{what}: {exc}") from None
    return host, port


def parse_blackout(text: str) -> tuple[float, float]:
    """``START:LEN`` in seconds -> ``(start, length)`` (argparse type)."""
    try:
        start, length = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected START:LEN in seconds") from None
    if not (0 <= start < math.inf and 0 < length < math.inf):  # NaN fails too
        raise argparse.ArgumentTypeError(f"{text!r}: need finite START >= 0 and LEN > 0")
    return start, length


class FaultProxy:
    """Forward UDP datagrams between a near peer and a far address, injecting faults.

    Parameters
    ----------
    listen : tuple of (str, int)
        Address the near peer sends to (port 0: pick one; see :attr:`listen_address`).
    to : tuple of (str, int)
        The far peer's address.
    faults : LinkFaults
    seed : int
        Seed of the fault generators (one per direction).
    allow_remote : bool
        Permit non-loopback addresses.

    Raises
    ------
    LinkError
        A remote address without ``allow_remote``, or a socket that cannot be bound.
    """

    def __init__(self, listen: tuple[str, int], to: tuple[str, int],
                 faults: LinkFaults | None = None, seed: int = 0,
                 allow_remote: bool = False) -> None:
        for host in (listen[0], to[0]):
            if not allow_remote and not is_loopback(host):
                raise LinkError(f"{host} is not a loopback address; pass --allow-remote "
                                "to allow it")
        self.faults = faults or LinkFaults()
        self.to = to
        self.near_peer: tuple[str, int] | None = None  # who sent to ``listen`` last
        self.stats = {d: DirectionStats() for d in DIRECTIONS}
        self._rng = {d: random.Random(f"{seed}:{d}") for d in DIRECTIONS}
        self._held: dict[str, _Pending | None] = dict.fromkeys(DIRECTIONS)
        self._queue: list[_Pending] = []
        self._seq = 0
        self._t0: float | None = None  # monotonic time of the first datagram
        self._stop = threading.Event()
        try:
            self.near = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.near.bind(listen)
            self.far = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.far.bind((listen[0], 0))
        except OSError as exc:
            raise LinkError(f"cannot bind {listen[0]}:{listen[1]} ({exc.strerror})") from None
        for s in (self.near, self.far):
            s.setblocking(False)

    @property
    def listen_address(self) -> tuple[str, int]:
        """The address the near peer must send to."""
        return self.near.getsockname()

    @property
    def far_address(self) -> tuple[str, int]:
        """The address the far peer sees our datagrams come from."""
        return self.far.getsockname()

    # -- running -------------------------------------------------------------------------

    def stop(self) -> None:
        """Ask :meth:`run` to return (thread-safe; signal handlers call it)."""
        self._stop.set()

    def run(self, duration: float | None = None) -> None:
        """Forward until :meth:`stop` or ``duration`` seconds of wall time."""
        end = None if duration is None else time.monotonic() + duration
        socks = [self.near, self.far]
        while not self._stop.is_set():
            now = time.monotonic()
            if end is not None and now >= end:
                break
            timeout = 0.1  # notice stop() soon
            if self._queue:
                timeout = min(timeout, max(0.0, self._queue[0].due - now))
            for held in self._held.values():
                if held is not None:
                    timeout = min(timeout, max(0.0, held.due - now))
            try:
                ready, _, _ = select.select(socks, [], [], timeout)
            except (OSError, ValueError):
                break
            for sock in ready:
                self._drain(sock)
            self._release(time.monotonic())

    def start_thread(self) -> threading.Thread:
        """Run in a daemon thread (tests); stop with :meth:`stop`."""
        thread = threading.Thread(target=self.run, name="fault-proxy", daemon=True)
        thread.start()
        return thread

    def close(self) -> None:
        """Close both sockets."""
        for s in (self.near, self.far):
            s.close()

    def inject(self, direction: str, data: bytes) -> None:
        """Send a datagram now, past the faults, as if the proxy forwarded it (fuzz tests).

        Parameters
        ----------
        direction : str
            ``"to_far"`` (from our far socket to ``to``) or ``"to_near"`` (from the listen
            socket to the near peer; dropped while no near peer is known).
        """
        self._send(direction, data)

    # -- internals -----------------------------------------------------------------------

    def _drain(self, sock: socket.socket) -> None:
        for _ in range(256):  # bounded: the other socket gets its turn
            try:
                data, sender = sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # e.g. ICMP port unreachable from a peer that went away
            if sock is self.near:
                self.near_peer = sender
                self._arrive("to_far", data)
            elif sender == self.to:
                self._arrive("to_near", data)

    def _arrive(self, direction: str, data: bytes) -> None:
        now = time.monotonic()
        if self._t0 is None:
            self._t0 = now
        st = self.stats[direction]
        st.received += 1
        f, rng = self.faults, self._rng[direction]
        if f.blacked_out(now - self._t0):
            st.blacked_out += 1
            return
        if f.loss and rng.random() < f.loss:
            st.lost += 1
            return
        copies = 2 if f.duplicate and rng.random() < f.duplicate else 1
        if copies == 2:
            st.duplicated += 1
        for i in range(copies):
            delay = f.delay_ms + (rng.uniform(0.0, f.jitter_ms) if f.jitter_ms else 0.0)
            st.delay_ms_max = max(st.delay_ms_max, delay)
            st.delay_ms_sum += delay
            item = _Pending(now + delay / 1000.0, self._next_seq(), direction, data)
            if i == 0 and f.reorder and self._held[direction] is None \
                    and rng.random() < f.reorder:
                st.reordered += 1
                item.due = max(item.due, now + REORDER_HOLD_S)
                self._held[direction] = item
                continue
            self._schedule(item)
            held = self._held[direction]
            if held is not None:
                held.due, held.seq = item.due, self._next_seq()  # right after this one
                self._held[direction] = None
                self._schedule(held)

    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def _schedule(self, item: _Pending) -> None:
        heapq.heappush(self._queue, item)

    def _release(self, now: float) -> None:
        for direction, held in self._held.items():
            if held is not None and held.due <= now:  # nothing overtook it in time
                self._held[direction] = None
                self._schedule(held)
        while self._queue and self._queue[0].due <= now:
            item = heapq.heappop(self._queue)
            self._send(item.direction, item.data)
            self.stats[item.direction].sent += 1

    def _send(self, direction: str, data: bytes) -> None:
        try:
            if direction == "to_far":
                self.far.sendto(data, self.to)
            elif self.near_peer is not None:
                self.near.sendto(data, self.near_peer)
        except OSError:
            pass  # peer gone: UDP semantics

    def summary(self) -> dict[str, Any]:
        """Faults and counters, JSON-ready."""
        out: dict[str, Any] = {"faults": asdict(self.faults)}
        for direction, st in self.stats.items():
            d = asdict(st)
            kept = st.received - st.lost - st.blacked_out
            d["delay_ms_mean"] = st.delay_ms_sum / max(1, kept + st.duplicated)
            del d["delay_ms_sum"]
            out[direction] = d
        return out

    def summary_line(self) -> str:
        """One line for the terminal."""
        parts = []
        for direction, st in self.stats.items():
            parts.append(f"{direction} in {st.received} out {st.sent} lost {st.lost} "
                         f"blackout {st.blacked_out} dup {st.duplicated} "
                         f"reordered {st.reordered} max delay {st.delay_ms_max:.1f} ms")
        return "proxy: " + "; ".join(parts)


# -- command line --------------------------------------------------------------------------


def add_fault_arguments(parser: argparse.ArgumentParser,
                        seed_flag: str = "--seed") -> None:
    """The fault flags shared by ``dualduct proxy`` and ``dualduct sim``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    seed_flag : str
        Name of the seed option (``dualduct sim`` calls it ``--fault-seed``).
    """
    g = parser.add_argument_group("link faults (UDP fault proxy)")
    g.add_argument("--loss", metavar="P", type=float, default=0.0,
                   help="probability of dropping a datagram, each direction")
    g.add_argument("--delay", metavar="MS", type=float, default=0.0, help="one-way delay")
    g.add_argument("--jitter", metavar="MS", type=float, default=0.0,
                   help="extra delay, uniform in [0, MS]")
    g.add_argument("--duplicate", metavar="P", type=float, default=0.0,
                   help="probability of sending a datagram twice")
    g.add_argument("--reorder", metavar="P", type=float, default=0.0,
                   help="probability of holding a datagram behind the next one")
    g.add_argument("--blackout", metavar="START:LEN", type=parse_blackout, action="append",
                   default=[], help="drop everything from START for LEN seconds (after the "
                                    "first datagram; repeatable)")
    g.add_argument(seed_flag, dest="fault_seed", metavar="N", type=int,
                   default=0, help="seed of the fault generators (default 0)")


def faults_from_args(args: argparse.Namespace) -> LinkFaults:
    """Build :class:`LinkFaults` from the fault flags (ValueError on bad values)."""
    return LinkFaults(loss=args.loss, delay_ms=args.delay, jitter_ms=args.jitter,
                      duplicate=args.duplicate, reorder=args.reorder,
                      blackouts=tuple(args.blackout))


def fault_flags(faults: LinkFaults, seed: int) -> list[str]:
    """Command-line flags that reproduce ``faults`` (for a ``dualduct proxy`` child)."""
    flags = ["--loss", repr(faults.loss), "--delay", repr(faults.delay_ms),
             "--jitter", repr(faults.jitter_ms), "--duplicate", repr(faults.duplicate),
             "--reorder", repr(faults.reorder), "--seed", str(seed)]
    for start, length in faults.blackouts:
        flags += ["--blackout", f"{start!r}:{length!r}"]
    return flags


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``dualduct proxy``."""
    parser.add_argument("--listen", metavar="ENDPOINT", required=True,
                        help="address the first peer sends to, e.g. 127.0.0.1:14540")
    parser.add_argument("--to", metavar="ENDPOINT", required=True,
                        help="address of the other peer, e.g. 127.0.0.1:14541")
    add_fault_arguments(parser)
    parser.add_argument("--duration", metavar="S",
                        type=flag_number(0.0, 1e6, exclusive_minimum=True),
                        help="stop after S seconds (wall clock)")
    parser.add_argument("--stats", metavar="FILE", help="write the counters as JSON at exit")
    parser.add_argument("--allow-remote", action="store_true",
                        help="permit non-loopback addresses (with a warning)")
    parser.add_argument("--exit-with-parent", action="store_true",
                        help="terminate when the parent process dies (Linux)")
    parser.add_argument("--quiet", action="store_true", help="no summary line")


def run(args: argparse.Namespace) -> int:
    """Run ``dualduct proxy`` with parsed options; return the exit code."""
    if args.exit_with_parent:
        from autopilot.processes import die_with_parent

        die_with_parent()
    try:
        faults = faults_from_args(args)
        proxy = FaultProxy(parse_address(args.listen, "--listen"),
                           parse_address(args.to, "--to"), faults, args.fault_seed,
                           allow_remote=args.allow_remote)
    except (LinkError, ValueError) as exc:
        print(f"dualduct proxy: error: {exc}", file=sys.stderr)
        return 2
    if args.allow_remote:
        print("dualduct proxy: warning: remote addresses allowed (--allow-remote)",
              file=sys.stderr)

    def on_signal(_signum: int, _frame: Any) -> None:
        proxy.stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        proxy.run(args.duration)
    finally:
        proxy.close()
        if args.stats:
            Path(args.stats).write_text(json.dumps(proxy.summary(), indent=2) + "\n")
        if not args.quiet:
            print(proxy.summary_line(), flush=True)
    return 0
