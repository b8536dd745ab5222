"""MAVLink 2 message signing: key files, and pymavlink's signature check counted and hardened.

A key file holds either exactly 32 raw bytes, or a passphrase that is hashed with SHA-256 as
MAVProxy's ``signing setup`` does (:func:`load_signing_key`).

With a key (pymavlink ``setup_signing``) outgoing packets are signed and incoming packets that
are unsigned (unless ``allow_unsigned`` accepts their message id), badly signed or replayed
(timestamp not newer than the last one of that stream) are dropped by pymavlink.
:class:`SigningGuard` wraps pymavlink's check to count the drops by reason, and to undo one
flaw: pymavlink stores a signed packet's timestamp before it checks the signature, so one forged
packet with a far-future timestamp would lock the real sender out.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from autopilot.wire.addresses import LinkError

_NEW_STREAM_SLACK = 6_000_000  # 10 us units: a new signed stream may lag us 1 min (pymavlink)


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


class SigningGuard:
    """Signing on one pymavlink connection, its signature drops counted by reason.

    Installs itself as the connection's signature check at construction, so the counts are
    right whether or not a key is ever set.

    Parameters
    ----------
    conn : pymavlink mavfile
        The connection (``mavutil.mavlink_connection``) whose packets are checked.
    """

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.mav = conn.mav
        self.rejected = 0  # packets pymavlink dropped for their signature, all reasons
        self.bad_signature = 0  # of which signed with another key (or damaged)
        self.replay = 0  # of which not newer than their stream's last timestamp
        self._check_signature = self.mav.check_signature
        self.mav.check_signature = self._checked_signature

    @property
    def enabled(self) -> bool:
        """True when a signing key is set."""
        return self.mav.signing.secret_key is not None

    @property
    def unsigned(self) -> int:
        """Drops of unsigned packets: those neither badly signed nor replayed."""
        return max(0, self.rejected - self.bad_signature - self.replay)

    def note_bad_data(self, msg: Any) -> bool:
        """Count a pymavlink BAD_DATA when a signature check dropped it; True when it did."""
        if "signature" not in getattr(msg, "reason", ""):
            return False
        self.rejected += 1
        return True

    def setup(self, key: bytes, allow_unsigned: Callable[[int], bool] | None = None,
              link_id: int = 0) -> None:
        """Enable MAVLink 2 signing with a 32-byte key (pymavlink ``setup_signing``).

        Parameters
        ----------
        key : bytes
            The 32-byte secret key.
        allow_unsigned : callable, optional
            ``allow_unsigned(msg_id) -> bool`` for unsigned packets accepted despite the key.
        link_id : int
            The MAVLink 2 link id our signatures carry.
        """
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
                self.replay += 1  # old timestamp (pymavlink: 1 min for new streams)
            else:
                self.bad_signature += 1
        return ok
