"""The lean codec against pymavlink, field by field, both directions, signed and unsigned.

Every example builds two pymavlink ``MAVLink`` objects in the same state: one packs or parses
with pymavlink, the other with :class:`~autopilot.wire.codec.LeanCodec`; the bytes, the
messages (every field, NaN and infinities included, headers, signature flags, raw buffers), the
BAD_DATA verdicts and every counter pymavlink keeps must be the same. The endpoint-level test
(real sockets) checks that ``MavLink.stats()`` counts hostile datagrams the same way.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from property_budget import examples

from autopilot.wire.codec import HOT_MESSAGES, LeanCodec
from autopilot.wire.dialect import mavlink

M = mavlink
KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
_INTS = {"uint8_t": (0, 2**8 - 1), "int8_t": (-2**7, 2**7 - 1), "uint16_t": (0, 2**16 - 1),
         "int16_t": (-2**15, 2**15 - 1), "uint32_t": (0, 2**32 - 1),
         "int32_t": (-2**31, 2**31 - 1), "uint64_t": (0, 2**64 - 1),
         "int64_t": (-2**63, 2**63 - 1)}
_COUNTERS = ("total_packets_received", "total_bytes_received", "total_receive_errors",
             "total_packets_sent", "total_bytes_sent", "seq")
_SIGNING_COUNTERS = ("sig_count", "goodsig_count", "badsig_count", "unsigned_count",
                     "reject_count", "timestamp")


def _value(ftype: str, length: int) -> st.SearchStrategy[Any]:
    if ftype == "char":
        return st.binary(max_size=length)
    if ftype in ("float", "double"):
        one: st.SearchStrategy[Any] = st.floats(width=32 if ftype == "float" else 64,
                                               allow_nan=True, allow_infinity=True)
        # zeros are common: they exercise the truncation of the payload's zero tail
        one = st.one_of(st.just(0.0), one)
    else:
        lo, hi = _INTS[ftype]
        one = st.one_of(st.just(0), st.integers(lo, hi))
    return st.lists(one, min_size=length, max_size=length) if length else one


@st.composite
def hot_messages(draw: st.DrawFn, ids: tuple[int, ...] = HOT_MESSAGES) -> Any:
    """A message of one of ``ids`` with arbitrary field values."""
    cls = M.mavlink_map[draw(st.sampled_from(ids))]
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    values = [draw(_value(t, lengths[f])) for f, t in
              zip(cls.fieldnames, cls.fieldtypes, strict=True)]
    return cls(*values)


@st.composite
def link_states(draw: st.DrawFn) -> dict[str, Any]:
    """Ids, sequence number and signing of one side of a link."""
    return {"system": draw(st.integers(0, 255)), "component": draw(st.integers(0, 255)),
            "seq": draw(st.integers(0, 255)), "signed": draw(st.booleans()),
            "link_id": draw(st.integers(0, 255)),
            "timestamp": draw(st.integers(0, 2**48 - 2**20))}


def _mav(state: dict[str, Any] | None = None) -> Any:
    s = state or {"system": 1, "component": 1, "seq": 0, "signed": False}
    mav = M.MAVLink(None, s["system"], s["component"])
    mav.robust_parsing = True
    mav.seq = s["seq"]
    if s["signed"]:
        mav.signing.secret_key = KEY
        mav.signing.sign_outgoing = True
        mav.signing.link_id = s["link_id"]
        mav.signing.timestamp = s["timestamp"]
    return mav


def _receiver(key: bytes | None, allow_unsigned: bool, timestamp: int) -> Any:
    mav = _mav()
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.timestamp = timestamp
        if allow_unsigned:
            mav.signing.allow_unsigned_callback = (
                lambda _m, msg_id: msg_id == M.MAVLINK_MSG_ID_ATTITUDE)
    return mav


def _same(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN (bit for bit, as the wire carries them)."""
    if isinstance(a, float) and isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b) or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def _assert_same_message(lean: Any, ref: Any) -> None:
    assert lean.get_type() == ref.get_type()
    assert type(lean) is type(ref)
    if ref.get_type() == "BAD_DATA":
        assert bytes(lean.data) == bytes(ref.data)
        assert lean.reason == ref.reason
        return
    assert bytes(lean.get_msgbuf()) == bytes(ref.get_msgbuf())
    assert lean._header.__dict__ == ref._header.__dict__
    assert (lean._signed, lean._link_id, lean._crc) == (ref._signed, ref._link_id, ref._crc)
    assert lean._payload == ref._payload
    assert lean._fieldnames == ref._fieldnames
    for name in ref._fieldnames:
        assert _same(getattr(lean, name), getattr(ref, name)), name


def _assert_same_counters(lean: Any, ref: Any) -> None:
    for name in _COUNTERS:
        assert getattr(lean, name) == getattr(ref, name), name
    for name in _SIGNING_COUNTERS:
        assert getattr(lean.signing, name) == getattr(ref.signing, name), name
    assert lean.signing.stream_timestamps == ref.signing.stream_timestamps
    assert bytes(lean.buf[lean.buf_index:]) == bytes(ref.buf[ref.buf_index:])


# -- encoding --------------------------------------------------------------------------------

@settings(max_examples=examples(400), deadline=None)
@given(msg=hot_messages(), state=link_states())
def test_packs_the_bytes_pymavlink_packs(msg: Any, state: dict[str, Any]) -> None:
    ours, theirs = _mav(state), _mav(state)
    assert LeanCodec(ours).pack(msg) == bytes(msg.pack(theirs))
    assert ours.signing.timestamp == theirs.signing.timestamp  # one tick per signed packet


def test_truncates_the_zero_tail_but_keeps_one_byte() -> None:
    zero = M.MAVLink_attitude_message(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    packet = LeanCodec(_mav()).pack(zero)
    assert packet[1] == 1  # payload length: one zero byte, as MAVLink 2 requires
    assert packet == bytes(zero.pack(_mav()))


def test_other_messages_are_packed_by_pymavlink() -> None:
    hb = M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    assert LeanCodec(_mav()).pack(hb) == bytes(hb.pack(_mav()))


# -- decoding --------------------------------------------------------------------------------

def _frames(msgs: list[Any], sender: dict[str, Any]) -> bytes:
    """Packets of ``msgs`` packed by pymavlink, with successive sequence numbers."""
    mav = _mav(sender)
    out = b""
    for m in msgs:
        out += bytes(m.pack(mav))
        mav.seq = (mav.seq + 1) % 256
    return out


def _check_parse(data: bytes, key: bytes | None, allow_unsigned: bool, stamp: int) -> None:
    ours, theirs = _receiver(key, allow_unsigned, stamp), _receiver(key, allow_unsigned, stamp)
    lean = LeanCodec(ours).parse(data)
    ref = theirs.parse_buffer(data) or []
    assert [m.get_type() for m in lean] == [m.get_type() for m in ref]
    for a, b in zip(lean, ref, strict=True):
        _assert_same_message(a, b)
    _assert_same_counters(ours, theirs)


receivers = st.tuples(st.sampled_from([None, KEY, OTHER_KEY]), st.booleans(),
                      st.integers(0, 2**48 - 2**20))
others = st.sampled_from([M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
                          M.MAVLink_command_ack_message(400, 0, 0, 0, 1, 191)])


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(msgs=st.lists(st.one_of(hot_messages(), others), min_size=1, max_size=4),
       sender=link_states(), receiver=receivers)
def test_parses_what_pymavlink_parses(msgs: list[Any], sender: dict[str, Any],
                                      receiver: tuple[bytes | None, bool, int]) -> None:
    _check_parse(_frames(msgs, sender), *receiver)


@st.composite
def damaged(draw: st.DrawFn) -> bytes:
    """A datagram of valid frames, then damaged: bit flips, cuts, insertions, MAVLink 1."""
    msgs = draw(st.lists(st.one_of(hot_messages(), others), min_size=1, max_size=3))
    data = bytearray(_frames(msgs, draw(link_states())))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["flip", "cut", "insert", "v1", "junk"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if kind == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == "cut":
            data = data[:at] + data[at + draw(st.integers(1, 8)):]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif kind == "v1":
            mav1 = M.MAVLink(None, 1, 1)
            data[at:at] = M.MAVLink_attitude_message(1, 0, 0, 0, 0, 0, 0).pack(
                mav1, force_mavlink1=True)
        else:
            data = bytearray(draw(st.binary(max_size=64))) + data
    return bytes(data)


@settings(max_examples=examples(600), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=damaged(), receiver=receivers)
def test_rejects_what_pymavlink_rejects(data: bytes,
                                        receiver: tuple[bytes | None, bool, int]) -> None:
    _check_parse(data, *receiver)


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=300), receiver=receivers)
def test_garbage_is_pymavlinks_to_judge(data: bytes,
                                        receiver: tuple[bytes | None, bool, int]) -> None:
    _check_parse(data, *receiver)


def test_a_replayed_signed_state_is_rejected_as_pymavlink_does() -> None:
    sender = {"system": 1, "component": 1, "seq": 0, "signed": True, "link_id": 0,
              "timestamp": 10**9}
    packet = _frames([M.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0, 0, 0)], sender)
    ours, theirs = _receiver(KEY, False, 10**9), _receiver(KEY, False, 10**9)
    codec = LeanCodec(ours)
    for _ in range(2):
        lean, ref = codec.parse(packet), theirs.parse_buffer(packet)
        assert [m.get_type() for m in lean] == [m.get_type() for m in ref]
    assert lean[0].get_type() == "BAD_DATA" and lean[0].reason == "Invalid signature"
    _assert_same_counters(ours, theirs)
    assert ours.signing.goodsig_count == 1 and ours.signing.badsig_count == 1


@pytest.mark.parametrize("msg_id", HOT_MESSAGES)
def test_every_hot_message_round_trips(msg_id: int) -> None:
    cls = M.mavlink_map[msg_id]
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    values = []
    for i, (f, t) in enumerate(zip(cls.fieldnames, cls.fieldtypes, strict=True)):
        one: Any = b"abc" if t == "char" else (0.25 * (i + 1) if "float" in t else i + 1)
        values.append([one] * lengths[f] if lengths[f] and t != "char" else one)
    msg = cls(*values)
    codec = LeanCodec(_mav())
    (back,) = LeanCodec(_mav()).parse(codec.pack(msg))
    assert back.get_type() == msg.get_type()
    for name in msg._fieldnames:
        assert _same(getattr(back, name), getattr(msg, name)), name


@pytest.mark.parametrize("flags", [0x02, 0x80, 0x03])
def test_unknown_incompat_flags_are_rejected_as_pymavlink_does(flags: int) -> None:
    packet = bytearray(_frames([M.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0, 0, 0)],
                               {"system": 1, "component": 1, "seq": 0, "signed": False}))
    packet[2] = flags  # with a good CRC over the changed header
    if flags & M.MAVLINK_IFLAG_SIGNED:
        packet += bytes(M.MAVLINK_SIGNATURE_BLOCK_LEN)
    crc_at = 10 + packet[1]
    crc = M.x25crc(bytes(packet[1:crc_at]))
    crc.accumulate(bytes((M.MAVLink_attitude_message.crc_extra,)))
    packet[crc_at:crc_at + 2] = struct.pack("<H", crc.crc)
    _check_parse(bytes(packet), None, False, 0)
    assert LeanCodec(_mav()).parse(bytes(packet))[0].get_type() == "BAD_DATA"


@pytest.mark.process  # MavLink opens a UDP socket (nothing is sent)
@pytest.mark.parametrize("key", [None, KEY])
def test_the_endpoint_counts_hostile_datagrams_as_with_pymavlink_alone(key: bytes | None
                                                                        ) -> None:
    from autopilot.wire.addresses import free_udp_port
    from autopilot.wire.endpoint import MavLink

    def link() -> MavLink:
        return MavLink(f"udpout:127.0.0.1:{free_udp_port()}", 1, 191, signing_key=key,
                       allow_unsigned=lambda msg_id: msg_id == M.MAVLINK_MSG_ID_HEARTBEAT)

    lean, plain = link(), link()
    plain.codec.parse = plain.mav.parse_buffer  # type: ignore[method-assign]
    try:
        @settings(max_examples=300, deadline=None,
                  suppress_health_check=[HealthCheck.too_slow])
        @given(data=st.one_of(damaged(), st.binary(max_size=80)))
        def check(data: bytes) -> None:
            a: list[Any] = []
            b: list[Any] = []
            lean._parse(data, a)
            plain._parse(data, b)
            assert [m.get_type() for m in a] == [m.get_type() for m in b]
            for x, y in zip(a, b, strict=True):
                _assert_same_message(x, y)
            assert lean.stats() == plain.stats()

        check()
        assert lean.stats()["bad_data"] > 0
        assert (lean.stats()["rejected_signature"] > 0) == (key is not None)
    finally:
        lean.close()
        plain.close()
