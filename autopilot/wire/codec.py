"""The lean MAVLink 2 codec of the messages sent every control period.

pymavlink packs and parses in pure Python, generically, through several layers of calls per
message (its C codec ``mavnative`` is gone and ``use_native`` is ignored). A lockstep period
carries the same few messages every time, so :class:`LeanCodec` handles those few itself, with
what pymavlink's generated message classes carry (``unpacker`` struct, ``crc_extra``,
``ordered_fieldnames``, ``orders`` and ``lengths`` of the arrays) and pymavlink's own CRC class
``x25crc`` (C ``fastcrc`` when installed), producing pymavlink message objects and the exact
bytes pymavlink would:

* encoding: MAVLink 2 framing with the link's sequence number and ids, the payload's zero tail
  truncated as MAVLink 2 requires (at least one byte kept), the SIGNED incompat flag and
  signature when the link signs (``mav.signing``: link id, timestamp and key, the timestamp
  advanced by one per packet, as pymavlink's ``MAVLink_message.sign_packet``);
* decoding: a whole UDP datagram frame by frame. A well-formed frame of a hot message with a
  good CRC is decoded here (truncated payloads zero-padded, the signature checked with the link's
  own ``mav.check_signature`` and counted in ``mav.signing`` as pymavlink's ``MAVLink.decode``
  does); any other complete frame goes to pymavlink's parser alone, and from the first thing
  that is not a complete MAVLink 2 frame with known flags (garbage, MAVLink 1, a bad CRC, a
  truncated frame) the rest of the datagram goes to pymavlink's parser, so everything that is
  not a valid hot message is judged, rejected and counted by pymavlink itself.

Only whole datagrams can be decoded this way (a serial byte stream splits frames); the endpoint
uses :meth:`LeanCodec.parse` on UDP links only.
"""

from __future__ import annotations

import hashlib
import operator
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from autopilot.wire.dialect import mavlink

M = mavlink
HOT_MESSAGES = (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                M.MAVLINK_MSG_ID_SET_ACTUATOR_CONTROL_TARGET,
                M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, M.MAVLINK_MSG_ID_ATTITUDE_TARGET,
                M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS)
"""Message ids the lean codec encodes and decodes: the state, the actuator command, the
reference and estimate messages the autopilot logs every step, and the servo feedback
``dualduct sim`` asks for at the control rate."""

_MAGIC = M.PROTOCOL_MARKER_V2
_SIGNED = M.MAVLINK_IFLAG_SIGNED
_SIG_LEN = M.MAVLINK_SIGNATURE_BLOCK_LEN
_HEADER = struct.Struct("<BBBBBBBHB")  # pymavlink MAVLink_header.pack, MAVLink 2
_CRC = struct.Struct("<H")
_SIGN_STAMP = struct.Struct("<BQ")  # link id, 48-bit timestamp (7 of its 9 bytes are sent)
_MIN_FRAME = 12  # header 10 + CRC 2, an empty payload
_mcrf4xx = getattr(M, "mcrf4xx", None)  # fastcrc's CRC, as pymavlink imported it (or None)
_EXTRA = [bytes((i,)) for i in range(256)]  # a crc_extra as the byte the CRC accumulates


@dataclass(frozen=True)
class Layout:
    """How one message class sits on the wire (from its pymavlink generated class)."""

    cls: Any  # the pymavlink message class
    msg_id: int
    crc_extra: int
    unpacker: struct.Struct  # the payload in wire order (arrays expanded)
    wire_fields: Callable[[Any], tuple[Any, ...]]  # message -> ordered_fieldnames values
    arrays: tuple[bool, ...]  # per wire-order field: an array to expand into the payload
    picks: tuple[tuple[int, int], ...]  # per constructor argument: (index in payload, length)
    has_strings: bool  # char[] fields: NUL-stripped bytes

    @classmethod
    def of(cls, msg_class: Any) -> Layout:
        """The layout of a pymavlink message class (``mavlink.MAVLink_*_message``)."""
        lengths = list(msg_class.lengths)
        picks = tuple((sum(lengths[:order]), lengths[order]) for order in msg_class.orders)
        types = dict(zip(msg_class.fieldnames, msg_class.fieldtypes, strict=True))
        # char[] fields are packed from the raw bytes the constructor keeps (``_name_raw``)
        wire_names = [f"_{f}_raw" if types[f] == "char" else f
                      for f in msg_class.ordered_fieldnames]
        return cls(msg_class, msg_class.id, msg_class.crc_extra, msg_class.unpacker,
                   operator.attrgetter(*wire_names),
                   tuple(n > 1 for n in lengths), picks, "s" in msg_class.unpacker.format)

    def payload(self, msg: Any) -> bytes:
        """The untruncated payload of ``msg`` (as the class's ``pack`` builds it)."""
        values = self.wire_fields(msg)
        if len(self.arrays) == 1:
            values = (values,)
        if any(self.arrays):
            flat: list[Any] = []
            for value, is_array in zip(values, self.arrays, strict=True):
                if is_array:
                    flat.extend(value)
                else:
                    flat.append(value)
            return self.unpacker.pack(*flat)
        return self.unpacker.pack(*values)

    def fields(self, payload: bytes | bytearray | memoryview) -> list[Any]:
        """Constructor arguments from a payload zero-padded or cut to the struct's size."""
        size = self.unpacker.size
        if len(payload) < size:
            payload = bytes(payload) + bytes(size - len(payload))
        t = self.unpacker.unpack_from(payload)
        out = [t[tip] if n == 1 else list(t[tip:tip + n]) for tip, n in self.picks]
        if self.has_strings:
            out = [v.rstrip(b"\x00") if isinstance(v, bytes) else v for v in out]
        return out


def _crc(data: bytes | bytearray | memoryview, crc_extra: int) -> int:
    """MAVLink's CRC-16/MCRF4XX over ``data`` then ``crc_extra``, computed as pymavlink does:
    its C ``fastcrc`` function when installed (called directly: pymavlink's ``x25crc`` wrapper
    costs five times the CRC itself), else its pure-Python ``x25crc``."""
    if _mcrf4xx is not None:
        return int(_mcrf4xx(_EXTRA[crc_extra], _mcrf4xx(bytes(data), 0xFFFF)))
    crc = M.x25crc(bytes(data))
    crc.accumulate(_EXTRA[crc_extra])
    return int(crc.crc)


class LeanCodec:
    """Encode and decode the hot messages of one pymavlink ``MAVLink`` object.

    Parameters
    ----------
    mav : pymavlink MAVLink
        The link's protocol object: ids, sequence number, signing state and parser.
    ids : iterable of int
        Message ids handled here (default :data:`HOT_MESSAGES`); the rest go to pymavlink.
    """

    def __init__(self, mav: Any, ids: Iterable[int] = HOT_MESSAGES) -> None:
        self.mav = mav
        self.layouts = {i: Layout.of(M.mavlink_map[i]) for i in ids}

    # -- encoding --------------------------------------------------------------------------

    def pack(self, msg: Any) -> bytes:
        """The packet of ``msg`` as ``msg.pack(mav)`` gives it (seq is the caller's to bump)."""
        layout = self.layouts.get(msg.id)
        if layout is None:
            return bytes(msg.pack(self.mav))
        payload = layout.payload(msg)
        payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 zero-tail truncation
        mav = self.mav
        signing = mav.signing
        signed = bool(signing.sign_outgoing)
        buf = _HEADER.pack(_MAGIC, len(payload), _SIGNED if signed else 0, 0, mav.seq,
                           mav.srcSystem, mav.srcComponent, layout.msg_id & 0xFFFF,
                           layout.msg_id >> 16) + payload
        buf += _CRC.pack(_crc(memoryview(buf)[1:], layout.crc_extra))
        if signed:
            buf += _SIGN_STAMP.pack(signing.link_id, signing.timestamp)[:7]
            buf += hashlib.sha256(signing.secret_key + buf).digest()[:6]
            signing.timestamp += 1
        return buf

    # -- decoding --------------------------------------------------------------------------

    def reset_parser(self) -> None:
        """Empty pymavlink's parse buffer (after hostile bytes, or a datagram's cut tail)."""
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = M.HEADER_LEN_V1 + 2

    def parse(self, data: bytes) -> list[Any]:
        """Every message of one whole datagram, as ``mav.parse_buffer`` returns them.

        BAD_DATA messages are included (the caller counts them); pymavlink's parser may keep
        a truncated tail in its buffer, as it would have.
        """
        mav = self.mav
        out: list[Any] = []
        n = len(data)
        off = 0
        while n - off >= _MIN_FRAME and data[off] == _MAGIC:
            flags = data[off + 2]
            if flags & ~_SIGNED:
                break  # unknown incompat flags: pymavlink rejects them
            end = off + _MIN_FRAME + data[off + 1] + (_SIG_LEN if flags & _SIGNED else 0)
            if end > n:
                break
            layout = self.layouts.get(data[off + 7] | data[off + 8] << 8 | data[off + 9] << 16)
            if layout is None:
                out.extend(mav.parse_buffer(data[off:end]) or ())
            else:
                msg = self._decode(layout, bytearray(data[off:end]), bool(flags & _SIGNED))
                if msg is None:
                    break  # bad CRC: pymavlink's verdict
                mav.total_bytes_received += end - off
                mav.total_packets_received += 1
                out.append(msg)
            off = end
        if off < n:
            out.extend(mav.parse_buffer(data[off:]) or ())
        return out

    def _decode(self, layout: Layout, frame: bytearray, signed: bool) -> Any | None:
        """One frame of a hot message, as pymavlink's ``MAVLink.decode``; None on a bad CRC.

        A frame whose signature pymavlink's policy rejects is its BAD_DATA "Invalid
        signature" (counted in ``total_receive_errors`` as pymavlink's parser does).
        """
        mav = self.mav
        crc_at = len(frame) - 2 - (_SIG_LEN if signed else 0)
        crc = frame[crc_at] | frame[crc_at + 1] << 8
        if crc != _crc(memoryview(frame)[1:crc_at], layout.crc_extra):
            return None
        src_system, src_component = frame[5], frame[6]
        if signed:
            mav.signing.sig_count += 1
        sig_ok = False
        if mav.signing.secret_key is not None:
            accept, sig_ok = self._signature_policy(frame, signed, src_system, src_component,
                                                    layout.msg_id)
            if not accept:
                mav.total_receive_errors += 1
                return M.MAVLink_bad_data(frame, "Invalid signature")
        msg = layout.cls(*layout.fields(memoryview(frame)[10:crc_at]))
        msg._signed = sig_ok
        if sig_ok:
            msg._link_id = frame[-13]
        msg._msgbuf = frame
        msg._payload = frame[6:crc_at]  # sic: the offset pymavlink's decode uses
        msg._crc = crc
        msg._header = M.MAVLink_header(layout.msg_id, frame[2], frame[3], frame[1], frame[4],
                                       src_system, src_component)
        return msg

    def _signature_policy(self, frame: bytearray, signed: bool, src_system: int,
                          src_component: int, msg_id: int) -> tuple[bool, bool]:
        """(accepted, signature good) by pymavlink's ``MAVLink.decode``, with its counters."""
        mav = self.mav
        signing = mav.signing
        sig_ok = accept = False
        if signed:
            sig_ok = accept = bool(mav.check_signature(frame, src_system, src_component))
            if sig_ok:
                signing.goodsig_count += 1
            else:
                signing.badsig_count += 1
        if not accept and signing.allow_unsigned_callback is not None:
            accept = bool(signing.allow_unsigned_callback(mav, msg_id))
            if accept:
                signing.unsigned_count += 1
            else:
                signing.reject_count += 1
        return accept, sig_ok
