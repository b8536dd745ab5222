"""MAVLink telemetry logs (``.tlog``) as MAVProxy and QGroundControl write them.

A tlog is a sequence of records, each an 8-byte big-endian timestamp in microseconds since the
Unix epoch followed by one raw MAVLink packet. pymavlink reads it with
``mavutil.mavlink_connection(path)`` and ``mavlogdump.py``. The two low bits of the timestamp are
pymavlink's link number; :class:`TlogWriter` writes link 0.

The writer buffers in memory and hands the buffer to the operating system at least every
``flush_interval`` seconds (a background thread covers idle periods) and on :meth:`close`, so a
killed process loses at most that much and a normal exit loses nothing. A write takes no lock
(a record is one append to a deque), so logging every packet of a 250 Hz loop stays cheap.
"""

from __future__ import annotations

import atexit
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

TLOG_STAMP = struct.Struct(">Q")
"""A record's timestamp: big-endian unsigned microseconds since the Unix epoch."""
_pack_stamp = TLOG_STAMP.pack


class TlogWriter:
    """Append-only tlog writer, safe to share between threads.

    Parameters
    ----------
    path : str or Path
        File to create (parent folders are created; an existing file is replaced).
    flush_interval : float
        Longest time [s] data may wait in the buffer before it is written to the file.
    clock : callable, optional
        Monotonic clock [s] for the flush schedule (tests inject one); default
        ``time.monotonic``.

    Examples
    --------
    >>> log = TlogWriter("run/sitl.tlog")        # doctest: +SKIP
    >>> log.write(msg.get_msgbuf())              # doctest: +SKIP
    >>> log.close()                              # doctest: +SKIP
    """

    def __init__(self, path: str | Path, flush_interval: float = 0.25,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # noqa: SIM115 - lifetime managed by close()
        # Records wait in a deque: append and popleft are atomic, so writers take no lock;
        # the lock only orders the (rare) drains into the file.
        self._pending: deque[bytes] = deque()
        self._lock = threading.Lock()
        self._interval = flush_interval
        self._clock = clock
        self._last_flush = self._clock()
        self._closed = threading.Event()
        self._written_records = 0
        self._thread = threading.Thread(target=self._flusher, name="tlog-flush", daemon=True)
        self._thread.start()
        atexit.register(self.close)

    @property
    def records(self) -> int:
        """Records written so far, buffered ones included."""
        return self._written_records + len(self._pending)

    def write(self, packet: bytes | bytearray, timestamp: float | None = None) -> None:
        """Append one raw MAVLink packet.

        Parameters
        ----------
        packet : bytes
            The packet exactly as sent or received (``msg.get_msgbuf()``).
        timestamp : float, optional
            Unix time [s] of the record; default now.
        """
        if self._file.closed:
            return
        if timestamp is None:
            timestamp = time.time()
        self._pending.append(_pack_stamp(int(timestamp * 1e6) & ~3) + packet)
        if self._clock() - self._last_flush >= self._interval:
            self.flush()

    def flush(self) -> None:
        """Write buffered records to the file now."""
        with self._lock:
            self._flush_locked()

    def _flush_locked(self) -> None:
        if self._file.closed:
            return
        pending = self._pending
        n = len(pending)
        if n:
            chunk = b"".join([pending.popleft() for _ in range(n)])
            self._file.write(chunk)
            self._written_records += n
        self._file.flush()
        self._last_flush = self._clock()

    def _flusher(self) -> None:
        while not self._closed.wait(self._interval / 2):
            if self._pending and self._clock() - self._last_flush >= self._interval / 2:
                self.flush()

    def close(self) -> None:
        """Flush and close; further writes are ignored. Safe to call twice."""
        self._closed.set()
        with self._lock:
            if self._file.closed:
                return
            self._flush_locked()
            self._file.close()
        atexit.unregister(self.close)

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._file.closed

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
