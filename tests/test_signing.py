"""MAVLink 2 signing end to end: a signed flight, forged and replayed commands dropped.

Separate processes over UDP on 127.0.0.1: ``dualduct sim``/``fly`` and ``python -m sitl``. Signing
is pymavlink's (``setup_signing`` via :class:`autopilot.wire.endpoint.MavLink`); forged packets are
pymavlink-signed packets with a flipped signature byte, a wrong key, or an old timestamp
(replay). Waits are bounded condition waits; checks are on counts and simulation time.
"""

from __future__ import annotations

import hashlib
import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from processes import ENV, ROOT, read_tlog, stop

from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.signing import load_signing_key

pytestmark = pytest.mark.process  # real sockets and separate processes

M = mavlink
WAIT = 20.0  # s, bound of every wall-clock wait
PASSPHRASE = b"correct horse battery staple\n"
RAW_KEY = bytes(range(100, 132))
WARNING = "readable by others"


def write_key(tmp_path: Path, data: bytes, mode: int = 0o600) -> Path:
    path = tmp_path / "signing.key"
    path.write_bytes(data)
    path.chmod(mode)
    return path


def short_mission(tmp_path: Path) -> Path:
    """pitch_hover_30 shortened: takeoff 2 s, level hold 3 s, land 3 s."""
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    data["name"] = "signed_hover"
    data["segments"] = [{"takeoff": {"altitude_m": 2.0, "duration_s": 2.0}},
                        {"hold": {"position_m": [0.0, 0.0, -2.0], "attitude_deg": [0, 0, 0],
                                  "duration_s": 3.0}},
                        {"land": {"duration_s": 3.0}}]
    path = tmp_path / "signed_hover.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_signed_mission_flies_and_logs_neither_key_nor_setup_signing(tmp_path):
    data = RAW_KEY
    key_file = write_key(tmp_path, data)  # 0600: no warning
    key = load_signing_key(key_file)
    run = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "autopilot", "sim", str(short_mission(tmp_path)),
                        "--signing-key", str(key_file), "--require-signed", "--log", str(run),
                        "--json"], capture_output=True, text=True, timeout=120, env=ENV, cwd=ROOT)
    summary = json.loads(r.stdout)
    # --require-signed on both sides: the flight only works if both derived the same key
    assert r.returncode == 0, (summary.get("failures"), summary.get("events"))
    assert summary["passed"] and summary["completed"] and summary["signing"]
    assert summary["link"]["rejected_signature"] == 0
    assert "signing rejected 0" in summary["sitl"]
    assert WARNING not in r.stderr and WARNING not in (run / "sitl.out").read_text()
    for name in ("autopilot.tlog", "sitl.tlog"):
        raw = (run / name).read_bytes()
        assert key not in raw and data.strip() not in raw
        msgs = read_tlog(run / name)
        assert len(msgs) > 1000
        assert not any(m.get_type() == "SETUP_SIGNING" for m in msgs)
        # what each side sent is signed (MAVLink 2 incompat flag 0x01)
        sent = [m for m in msgs if m.get_srcComponent() == (191 if name[0] == "a" else 1)]
        assert sent and all(m.get_msgbuf()[2] & M.MAVLINK_IFLAG_SIGNED for m in sent)


class SignedSitl:
    """A real-time SITL child with a key, its signed companion link, and what it sent."""

    def __init__(self, tmp_path: Path, key_file: Path) -> None:
        port = free_udp_port()
        self.link = MavLink(f"udpin:127.0.0.1:{port}", 1, 191,
                            signing_key=load_signing_key(key_file))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--companion", f"udpout:127.0.0.1:{port}",
             "--signing-key", str(key_file), "--exit-with-parent",
             "--firmware", "ideal"],  # the core's rules (50 Hz ATTITUDE, arming anywhere)
            cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.received: list[Any] = []
        self._seen = 0
        self.expect(lambda m: m.get_type() == "HEARTBEAT", "a signed HEARTBEAT")
        self.address = self.link.conn.last_address  # the SITL's companion socket

    def expect(self, cond: Callable[[Any], bool], what: str) -> Any:
        """First message not looked at yet that passes ``cond`` (bounded wait)."""
        deadline = time.monotonic() + WAIT
        while True:
            while self._seen < len(self.received):
                m = self.received[self._seen]
                self._seen += 1
                if cond(m):
                    return m
            if time.monotonic() >= deadline:
                raise AssertionError(f"timed out waiting for {what}")
            if self.proc.poll() is not None:
                raise AssertionError(f"SITL exited: {self.proc.stderr.read()}")
            self.received.extend(self.link.recv(0.2))

    def ack(self, command: int) -> Any:
        return self.expect(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                           f"COMMAND_ACK {command}")

    def counts(self, unsigned: int, bad: int, replay: int) -> dict[str, int]:
        """Wait until NAMED_VALUE_INT rej_* reach these counts; return the values reported."""
        want = {"rej_unsign": unsigned, "rej_badsig": bad, "rej_replay": replay}
        got: dict[str, int] = {}

        def reached(m: Any) -> bool:
            if m.get_type() == "NAMED_VALUE_INT" and m.name in want:
                got[m.name] = m.value
            return all(got.get(k, -1) >= v for k, v in want.items())

        self.expect(reached, f"rejection counts {want}")
        return got

    def stop(self) -> tuple[str, str]:
        """SIGINT; return the exit summary line and stderr."""
        self.proc.send_signal(signal.SIGINT)
        out, err = self.proc.communicate(timeout=WAIT)
        return out.strip().splitlines()[-1], err


def cmd(link: MavLink, command: int, *params: float) -> Any:
    p = (list(params) + [0.0] * 7)[:7]
    return link.mav.command_long_encode(1, 1, command, 0, *p)


def test_sitl_with_a_key_drops_unsigned_forged_and_replayed_commands(tmp_path):
    key_file = write_key(tmp_path, PASSPHRASE, 0o644)  # the test derives it as the SITL must
    sitl = SignedSitl(tmp_path, key_file)
    dest = f"udpout:{sitl.address[0]}:{sitl.address[1]}"
    plain = MavLink(dest, 1, 191)  # same identity as the companion, no key
    wrong = MavLink(dest, 1, 191, signing_key=hashlib.sha256(b"not the key").digest())
    wrong.mav.signing.timestamp += 360_000_000  # 1 h ahead: must not poison the stream
    arm, interval = M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_SET_MESSAGE_INTERVAL
    disarmed = "HEARTBEAT disarmed"
    try:
        # unsigned: ARM, a stream rate change (ATTITUDE to 1 Hz), actuator commands
        unsigned = [cmd(plain, arm, 1), cmd(plain, interval, M.MAVLINK_MSG_ID_ATTITUDE, 1e6)]
        unsigned += [plain.mav.set_actuator_control_target_encode(0, 0, 1, 1, [0.5] * 8),
                     plain.mav.hil_actuator_controls_encode(0, [0.5] * 16, 0, 0)] * 3
        for msg in unsigned:
            plain.send(msg)
        assert sitl.counts(len(unsigned), 0, 0) == {
            "rej_unsign": len(unsigned), "rej_badsig": 0, "rej_replay": 0}
        assert not any(m.get_type() == "COMMAND_ACK" for m in sitl.received)
        hb = sitl.expect(lambda m: m.get_type() == "HEARTBEAT", disarmed)
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        a = sitl.expect(lambda m: m.get_type() == "ATTITUDE", "ATTITUDE")
        b = sitl.expect(lambda m: m.get_type() == "ATTITUDE", "ATTITUDE")
        assert b.time_boot_ms - a.time_boot_ms == 20  # still 50 Hz (sim time)

        # signed ARM then DISARM are obeyed; keep the ARM packet to replay it later
        arm_msg = cmd(sitl.link, arm, 1)
        sitl.link.send(arm_msg)
        captured = bytes(arm_msg.get_msgbuf())
        assert sitl.ack(arm).result == M.MAV_RESULT_ACCEPTED
        sitl.link.send(cmd(sitl.link, arm, 0))
        assert sitl.ack(arm).result == M.MAV_RESULT_ACCEPTED
        n_ack = sum(m.get_type() == "COMMAND_ACK" for m in sitl.received)

        # badly signed: the right link id but a wrong key; a flipped signature byte
        wrong.send(cmd(wrong, arm, 1))
        flipped = bytearray(cmd(sitl.link, arm, 1).pack(sitl.link.mav))
        flipped[-1] ^= 0x5A
        plain.conn.write(bytes(flipped))
        # replayed: the captured signed ARM, its timestamp now older than the stream's
        plain.conn.write(captured)
        got = sitl.counts(len(unsigned), 2, 1)
        assert got == {"rej_unsign": len(unsigned), "rej_badsig": 2, "rej_replay": 1}
        assert sum(m.get_type() == "COMMAND_ACK" for m in sitl.received) == n_ack
        hb = sitl.expect(lambda m: m.get_type() == "HEARTBEAT", disarmed)
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        texts = [m.text for m in sitl.received if m.get_type() == "STATUSTEXT"]
        assert f"Signing: dropped unsign {len(unsigned)} badsig 2 replay 1" in texts

        # still serving signed traffic: a fresh signed ARM is accepted
        sitl.link.send(cmd(sitl.link, arm, 1))
        assert sitl.ack(arm).result == M.MAV_RESULT_ACCEPTED
        sitl.expect(lambda m: m.get_type() == "HEARTBEAT" and
                    m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, "HEARTBEAT armed")
        line, err = sitl.stop()
        assert WARNING in err
        assert (f"signing rejected {len(unsigned) + 3} (unsigned {len(unsigned)}, "
                "bad_signature 2, replay 1)") in line
    finally:
        if sitl.proc.poll() is None:
            sitl.proc.kill()
            sitl.proc.wait()
        for link in (plain, wrong, sitl.link):
            link.close()


def test_require_signed_autopilot_ignores_unsigned_state_and_never_arms(tmp_path):
    mission = short_mission(tmp_path)
    key_file = write_key(tmp_path, PASSPHRASE, 0o644)
    port, gcs_port = free_udp_port(), free_udp_port()
    gcs = MavLink(f"udpin:127.0.0.1:{gcs_port}", 255, 190)
    sitl = subprocess.Popen([sys.executable, "-m", "sitl", "--mission", str(mission),
                             "--companion", f"udpout:127.0.0.1:{port}", "--gcs",
                             f"udpout:127.0.0.1:{gcs_port}", "--lockstep", "--exit-with-parent"],
                            env=ENV, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    pilot = subprocess.Popen([sys.executable, "-m", "autopilot", "fly", str(mission),
                              "--connect", f"udpin:127.0.0.1:{port}", "--signing-key",
                              str(key_file), "--require-signed", "--log", str(tmp_path / "run"),
                              "--json"], env=ENV, cwd=tmp_path, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    heartbeats: list[Any] = []
    try:
        deadline = time.monotonic() + 60.0  # the autopilot's connect timeout is 20 s
        while pilot.poll() is None and time.monotonic() < deadline:
            heartbeats += [m for m in gcs.recv(0.2) if m.get_type() == "HEARTBEAT"]
        assert pilot.poll() is not None, "the autopilot did not give up"
        out, err = pilot.communicate()
        sitl.send_signal(signal.SIGINT)
        sitl_out, _ = sitl.communicate(timeout=WAIT)
    finally:
        stop(pilot, sitl)
        gcs.close()
    summary = json.loads(out)
    assert pilot.returncode == 1 and not summary["completed"]
    assert f"{key_file} is readable by others" in err
    assert "no flight controller" in summary["reason"]
    assert re.search(r"dropped \d+ unsigned or badly signed packets", summary["reason"])
    assert len(heartbeats) >= 5
    assert not any(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED for m in heartbeats)
    assert "ticks 0" in sitl_out  # no actuator command ever reached the SITL
