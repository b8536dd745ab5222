"""autopilot.link: endpoints, counters, damaged datagrams, signing hook (real UDP sockets)."""

from __future__ import annotations

import hashlib
import socket
import time
from pathlib import Path

import pytest

from autopilot.wire.addresses import LinkError, free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.signing import load_signing_key


def _pair(**server_kw: object) -> tuple[MavLink, MavLink, int]:
    port = free_udp_port()
    server = MavLink(f"udpin:127.0.0.1:{port}", 1, 1, **server_kw)
    client = MavLink(f"udpout:127.0.0.1:{port}", 1, 191)
    return server, client, port


def _heartbeat(link: MavLink) -> object:
    return link.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                     mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def _drain(link: MavLink, n: int, timeout: float = 10.0) -> list:
    out: list = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        out += link.recv(0.2)
    return out


@pytest.mark.process
def test_mavlink2_and_round_trip_counters() -> None:
    server, client, _ = _pair()
    try:
        client.send(_heartbeat(client))
        m = server.recv_match("HEARTBEAT", timeout=10)
        assert m is not None and m.get_msgbuf()[0] == 0xFD  # MAVLink 2 frame
        assert (m.get_srcSystem(), m.get_srcComponent()) == (1, 191)
        server.queue(server.mav.attitude_encode(1, 0, 0, 0, 0, 0, 0))
        server.queue(server.mav.local_position_ned_encode(1, 0, 0, 0, 0, 0, 0))
        server.flush()  # one datagram, two packets
        got = _drain(client, 2)
        assert [g.get_type() for g in got] == ["ATTITUDE", "LOCAL_POSITION_NED"]
        assert server.stats()["packets_out"] == 2 and client.stats()["packets_in"] == 2
    finally:
        server.close()
        client.close()


@pytest.mark.process
def test_damaged_datagrams_are_counted_and_do_not_eat_the_next_packet() -> None:
    server, client, port = _pair()
    try:
        good = bytes(_heartbeat(client).pack(client.mav))
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.sendto(good[:9], ("127.0.0.1", port))  # truncated frame
        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0xFF
        raw.sendto(bytes(bad_crc), ("127.0.0.1", port))
        raw.sendto(b"\x00garbage\xff" * 5, ("127.0.0.1", port))
        raw.sendto(good, ("127.0.0.1", port))
        raw.close()
        got = _drain(server, 1)
        assert [g.get_type() for g in got] == ["HEARTBEAT"]
        assert server.bad_data >= 3
    finally:
        server.close()
        client.close()


def test_network_endpoints_must_be_loopback_unless_allowed() -> None:
    with pytest.raises(LinkError, match="loopback"):
        MavLink("udpin:0.0.0.0:14555", 1, 1)
    with pytest.raises(LinkError):
        MavLink("udpin:127.0.0.1:notaport", 1, 1)


def test_signing_key_files(tmp_path: Path) -> None:
    raw = tmp_path / "raw.key"
    raw.write_bytes(bytes(range(32)))
    assert load_signing_key(raw) == bytes(range(32))
    phrase = tmp_path / "phrase.key"
    phrase.write_text("correct horse battery staple\n")
    assert load_signing_key(phrase) == hashlib.sha256(b"correct horse battery staple").digest()
    empty = tmp_path / "empty.key"
    empty.write_text("  \n")
    with pytest.raises(LinkError):
        load_signing_key(empty)


@pytest.mark.process
def test_signed_link_drops_unsigned_and_wrongly_signed_packets() -> None:
    key = hashlib.sha256(b"dualduct").digest()
    server, plain, port = _pair(signing_key=key)
    signed = MavLink(f"udpout:127.0.0.1:{port}", 1, 191, signing_key=key)
    wrong = MavLink(f"udpout:127.0.0.1:{port}", 1, 192,
                    signing_key=hashlib.sha256(b"other").digest())
    try:
        plain.send(_heartbeat(plain))
        wrong.send(_heartbeat(wrong))
        signed.send(_heartbeat(signed))
        got = _drain(server, 1)
        assert [(g.get_type(), g.get_srcComponent()) for g in got] == [("HEARTBEAT", 191)]
        assert got[0].get_signed()
        deadline = time.monotonic() + 5
        while server.signing_guard.rejected < 2 and time.monotonic() < deadline:
            server.recv(0.1)
        assert server.signing_guard.rejected == 2
    finally:
        for link in (server, plain, signed, wrong):
            link.close()
