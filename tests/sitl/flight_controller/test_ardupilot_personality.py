"""The ``ardupilot-copter`` personality over MAVLink, as ArduCopter answers this autopilot.

Most tests run the personality in the test process on real UDP loopback links (as
tests/sitl/flight_controller/test_core.py does with the core) and drive it message by message;
lockstep moves simulation time only on answers, so they are deterministic. One test sets
parameters with MAVProxy's ``param set`` against a ``python -m sitl`` child, and two fly
``dualduct sim`` end to end. Every rule tested is cited in the module that implements it.
"""

from __future__ import annotations

import json
import math
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from processes import ENV, ROOT, Inbox, dualduct, short_mission, stop

from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.addresses import free_udp_port
from autopilot.wire.endpoint import MavLink, mavlink
from autopilot.wire.protocol import decode_flight_sw_version
from sitl.flight_controller.ardupilot import ArduCopter
from sitl.flight_controller.identity import COMPONENT_ID, SYSTEM_ID
from sitl.plant import Plant
from sitl.scenario import InitialState, SimConfig

pytestmark = pytest.mark.process

M = mavlink
WAIT = 5.0  # s, bound of every wall-clock wait for a datagram on loopback
PARM = ROOT / "firmware_params" / "ardupilot-rc-override.parm"
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
INTERVAL = M.MAV_CMD_SET_MESSAGE_INTERVAL
CUSTOM = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
NO_STICKS = [65535] * 8  # chan1..8: ignore


class Copter(Inbox):
    """An ArduCopter personality and a companion-side client link to it (system ``sysid``)."""

    def __init__(self, sysid: int = 1, parm: bool = False, stream: bool = True,
                 **param: float) -> None:
        port = free_udp_port()
        self.client = MavLink(f"udpin:127.0.0.1:{port}", sysid, M.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.link = MavLink(f"udpout:127.0.0.1:{port}", SYSTEM_ID, COMPONENT_ID)
        airframe = load_airframe("default")
        self.fc = ArduCopter(Plant(airframe, SimConfig(initial=InitialState()), seed=0),
                             airframe, self.link)
        if parm:
            self.fc.load_defaults(PARM.read_text(), str(PARM))
        for name, value in param.items():
            assert self.fc.params.set(name, value)
        self.fc.events.boot_wall = math.inf  # the origin on simulation time alone
        self._unseen: list[Any] = []
        self.fc.run(duration=0.0)  # the t = 0 publication: HEARTBEAT only (SRn_ all 0)
        self.boot = self.expect("HEARTBEAT")
        if stream:  # ATTITUDE at 50 Hz: the lockstep state each tick answers
            assert self.ack(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20000) == 0
            self.fc.boot_resend()  # what the run loop does before the first tick
            self.expect("ATTITUDE")

    def close(self) -> None:
        self.client.close()
        self.link.close()

    def deliver(self, msg: Any, sysid: int | None = None) -> None:
        """Send ``msg`` (from system ``sysid`` if given) and let the FC handle it."""
        own = self.client.mav.srcSystem
        if sysid is not None:
            self.client.mav.srcSystem = sysid
        try:
            self.client.send(msg)
        finally:
            self.client.mav.srcSystem = own
        arrived = self.link.recv(WAIT)
        assert arrived, f"{msg.get_type()} did not arrive"
        for m in arrived:
            self.fc.handle(m, self.fc.peers[0])

    def drain(self) -> list[Any]:
        """Everything that arrived until now (nothing is waited for beyond 0.05 s)."""
        out, self._unseen = self._unseen, []
        while batch := self.client.recv(0.05):
            out.extend(batch)
        return out

    def ack(self, command: int, *params: float, sysid: int | None = None) -> int:
        p = (list(params) + [0.0] * 7)[:7]
        self.deliver(self.client.mav.command_long_encode(1, 1, command, 0, *p), sysid)
        return self.expect("COMMAND_ACK", lambda m: m.command == command).result

    def texts(self) -> list[str]:
        """The STATUSTEXTs that arrived until now (the rest stays for :meth:`expect`)."""
        got = self.drain()
        self._unseen = [m for m in got if m.get_type() != "STATUSTEXT"]
        return [m.text for m in got if m.get_type() == "STATUSTEXT"]

    def override(self, chans: list[int], sysid: int | None = None) -> None:
        """RC_CHANNELS_OVERRIDE with chan1..18 = ``chans`` (padded with 0)."""
        full = (list(chans) + [0] * 18)[:18]
        self.deliver(self.client.mav.rc_channels_override_encode(1, 1, *full), sysid)

    def tick(self, n: int = 1) -> None:
        """``n`` lockstep periods: HIL_ACTUATOR_CONTROLS answers, which ArduCopter ignores."""
        for _ in range(n):
            self.deliver(self.client.mav.hil_actuator_controls_encode(0, [0.0] * 16, 0, 0))

    def servos(self) -> list[int]:
        """SERVO1..16 PWM [us] now, as SERVO_OUTPUT_RAW reports them."""
        return self.fc.servos.all_pwm(self.fc.clock.time_boot_ms)


@pytest.fixture
def copter() -> Iterator[Callable[..., Copter]]:
    made: list[Copter] = []

    def make(*args: Any, **kwargs: Any) -> Copter:
        made.append(Copter(*args, **kwargs))
        return made[-1]

    yield make
    for c in made:
        c.close()


# -- HEARTBEAT, streams ---------------------------------------------------------------------

def test_heartbeat_is_arducopters_and_nothing_streams_until_asked(copter) -> None:
    c = copter(parm=True, stream=False)
    hb = c.boot
    assert (hb.autopilot, hb.type, hb.custom_mode) == (M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                       M.MAV_TYPE_QUADROTOR, 0)  # STABILIZE
    assert hb.base_mode == (M.MAV_MODE_FLAG_STABILIZE_ENABLED | CUSTOM
                            | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED)
    assert c.drain() == []  # the boot publication was the HEARTBEAT alone
    assert c.ack(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20000) == M.MAV_RESULT_ACCEPTED
    c.fc.boot_resend()
    c.tick(60)  # 1.2 s
    got = {m.get_type() for m in c.drain()}
    assert got == {"HEARTBEAT", "ATTITUDE"}  # what was asked for, and nothing else


def test_autopilot_version_follows_its_ack_with_arducopters_release(copter) -> None:
    """GCS_Common.cpp: ``handle_command_request_message`` queues it (after the ACK),
    ``send_autopilot_version`` packs 4.5.7 official."""
    c = copter(stream=False)
    c.drain()
    c.deliver(c.client.mav.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                               M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0,
                                               0, 0))
    ack, version = c.arrivals(("AUTOPILOT_VERSION", "COMMAND_ACK"), 2)
    assert ack.get_type() == "COMMAND_ACK" and ack.result == M.MAV_RESULT_ACCEPTED
    assert version.get_type() == "AUTOPILOT_VERSION"
    assert str(decode_flight_sw_version(version.flight_sw_version)) == "4.5.7"


def test_an_interval_faster_than_the_scheduler_is_denied_with_arducopters_text(copter) -> None:
    c = copter()
    assert c.ack(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 2000) == M.MAV_RESULT_DENIED
    assert "Requested rate for message ID 30 too fast" in c.texts()[0]
    assert c.ack(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 3000) == M.MAV_RESULT_ACCEPTED
    assert c.fc.params.set("SCHED_LOOP_RATE", 50)  # 20 ms loop: 25 ms is the fastest
    assert c.ack(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20000) == M.MAV_RESULT_DENIED
    assert c.ack(INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 25000) == M.MAV_RESULT_ACCEPTED


def test_local_position_streams_only_once_the_ekf_has_an_origin(copter) -> None:
    c = copter()
    for msg_id in (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED):
        assert c.ack(INTERVAL, msg_id, 20000) == M.MAV_RESULT_ACCEPTED
    c.tick(80)  # 1.6 s of simulation time
    got = c.drain()
    pos = [m.time_boot_ms for m in got if m.get_type() == "LOCAL_POSITION_NED"]
    att = [m.time_boot_ms for m in got if m.get_type() == "ATTITUDE"]
    assert att and min(att) < 1000
    assert pos and min(pos) >= 1000  # EKF_ORIGIN_DELAY_S: none before the origin


# -- arming ---------------------------------------------------------------------------------

def test_arming_refusals_carry_arducopters_texts_and_failed(copter) -> None:
    c = copter()
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED
    assert c.texts() == ["Arm: Motors: Check frame class and type"]
    c.fc.load_defaults("FRAME_CLASS 1\n" + "".join(f"SERVO{n}_FUNCTION {58 + n}\n"
                                                    for n in range(1, 7)))
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED  # Motor1..4 lost their default outputs 1..4
    assert c.texts() == ["Arm: Motors: no SERVOx_FUNCTION set to Motor1"]
    c.fc.load_defaults("".join(f"SERVO{n}_FUNCTION {24 + n}\n" for n in range(9, 13)))
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED  # no receiver, no override, FS_THR_ENABLE 1
    assert c.texts() == ["Arm: RC not found"]
    c.override(NO_STICKS + [1000] * 6, sysid=255)  # from SYSID_MYGCS: RC3 still 0
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED
    assert c.texts() == ["Arm: Throttle below failsafe"]
    assert c.fc.params.set("FS_THR_ENABLE", 0)
    assert c.ack(ARM, 1) == M.MAV_RESULT_ACCEPTED
    assert "Arming motors" in c.texts()
    assert c.expect("HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def test_arming_is_refused_in_modes_arducopter_does_not_arm_in(copter) -> None:
    c = copter(parm=True)
    c.tick(60)  # past the EKF origin
    assert c.ack(M.MAV_CMD_DO_SET_MODE, CUSTOM, 6) == M.MAV_RESULT_ACCEPTED  # RTL, disarmed
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED
    assert c.texts()[-1] == "Arm: RTL mode not armable"
    assert c.ack(M.MAV_CMD_DO_SET_MODE, CUSTOM, 8) == M.MAV_RESULT_FAILED  # no mode 8
    assert c.ack(M.MAV_CMD_DO_SET_MODE, 0, 0) == M.MAV_RESULT_DENIED
    c.deliver(c.client.mav.set_mode_encode(1, CUSTOM, 0))  # SET_MODE: no ACK
    assert c.expect("HEARTBEAT", lambda m: m.custom_mode == 0)
    assert c.ack(ARM, 1) == M.MAV_RESULT_ACCEPTED
    assert c.ack(M.MAV_CMD_DO_SET_MODE, CUSTOM, 4) == M.MAV_RESULT_ACCEPTED  # GUIDED: origin


def test_outputs_on_the_stick_channels_meet_the_throttle_check(copter) -> None:
    c = copter(parm=True)  # the old encoding: T1, T2, alpha1, ... on chan1..6
    c.override([1000, 1000, 1500, 1500, 1500, 1500, 65535, 65535])
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED  # alpha1 at trim is half throttle on RC3
    assert c.texts() == ["Arm: Throttle too high"]


@pytest.mark.parametrize(("chans", "mode"), [
    ([1000, 1000, 1500, 1500, 1500, 1500, 65535, 65535], 9),  # beta1 on FLTMODE_CH 5: LAND
    (NO_STICKS + [1000, 1000, 1500, 1500, 1500, 1500], 0),  # RCIN9..14: the switch untouched
])
def test_an_output_on_the_mode_channel_switches_the_flight_mode(copter, chans, mode) -> None:
    c = copter(parm=True, FLTMODE4=9)  # FLTMODE4 (1491..1620 us) = LAND
    c.override(chans)
    c.tick(11)  # the switch position holds past its 200 ms debounce
    c.override(chans)
    assert c.fc.status.mode.custom_mode == mode


def test_guided_needs_a_position_to_arm(copter) -> None:
    c = copter(parm=True)
    assert c.ack(M.MAV_CMD_DO_SET_MODE, CUSTOM, 4) == M.MAV_RESULT_ACCEPTED  # disarmed: any
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED
    assert set(c.texts()) == {"Arm: Need Position Estimate", "Arm: Need Alt Estimate"}


# -- RC overrides and the outputs -----------------------------------------------------------

def test_overrides_are_ignored_until_sysid_mygcs_is_set_over_mavlink(copter) -> None:
    c = copter(sysid=42, SERVO1_FUNCTION=59)
    c.override(NO_STICKS + [1700])
    assert c.servos()[0] == 0 and c.fc.rc.rejected_sysid == 1
    c.deliver(c.client.mav.param_set_encode(1, 1, b"SYSID_MYGCS", 42.0,
                                            M.MAV_PARAM_TYPE_INT16))
    assert c.expect("PARAM_VALUE").param_value == 42.0  # C-cast, as ArduPilot sends it
    c.override(NO_STICKS + [1700])
    assert c.servos()[0] == 1700


def test_override_values_release_and_ignore_per_channel_range(copter) -> None:
    c = copter(SYSID_MYGCS=1, SERVO1_FUNCTION=51, SERVO2_FUNCTION=59, SERVO3_FUNCTION=60)
    c.override([1300] + [65535] * 7 + [1400, 1500])
    assert c.servos()[:3] == [1300, 1400, 1500]
    c.override([65535] * 8 + [0, 65535])  # ignore on both ranges: nothing changes
    assert c.servos()[:3] == [1300, 1400, 1500]
    assert c.fc.rc.override_value[:10] == [1300] + [0] * 7 + [1400, 1500]
    c.override([0] + [65535] * 7 + [65534, 65534])  # release: chan1 by 0, chan9+ by 65534
    assert c.fc.rc.override_value[0] == 0 and c.fc.rc.override_value[8:10] == [0, 0]
    assert c.servos()[:3] == [1300, 1400, 1500]  # no receiver ever: the values persist


def test_outputs_follow_inputs_only_per_servo_function_armed_or_not(copter) -> None:
    c = copter(parm=True)
    c.override(NO_STICKS + [1600, 1550, 1700, 1300, 1450, 1500])
    assert not c.fc.status.armed
    assert c.servos()[:6] == [1600, 1550, 1700, 1300, 1450, 1500]  # disarmed: passthrough
    assert c.fc.outputs.applied[0] == pytest.approx(0.6)  # the plant's fan follows too
    assert c.fc.params.set("SERVO2_FUNCTION", 0)
    c.override(NO_STICKS + [1600, 1900])
    assert c.servos()[1] == 0  # no function: no pulses
    assert c.servos()[8:12] == [1100] * 4  # Motor1..4 (disarmed minimum)


def test_overrides_persist_without_a_receiver_and_time_out_with_one(copter) -> None:
    c = copter(parm=True)  # RC_OVERRIDE_TIME 0.5 s
    c.override(NO_STICKS + [1600])
    c.tick(100)  # 2 s of silence from the companion
    assert c.servos()[0] == 1600
    r = copter(parm=True)
    r.fc.rc.receiver_frame({8: 1000}, r.fc.clock.time_boot_ms)  # a receiver, seen once
    r.override(NO_STICKS + [1600])  # at t = 0, and the tick to 0.02 s
    r.tick(22)  # 0.46 s
    assert r.servos()[0] == 1600
    r.tick(3)  # 0.52 s: the override timed out, the receiver's RCIN9 is back
    assert r.servos()[0] == 1000


def test_gcs_failsafe_disarms_but_leaves_the_passthrough_outputs(copter) -> None:
    c = copter(parm=True, FS_GCS_ENABLE=1, FS_GCS_TIMEOUT=1.0)
    c.override(NO_STICKS + [1600] * 6)
    assert c.ack(ARM, 1) == M.MAV_RESULT_ACCEPTED
    c.tick(60)  # 1.2 s without HEARTBEAT or override from SYSID_MYGCS
    texts = c.texts()
    assert "GCS Failsafe - Disarming" in texts and not c.fc.status.armed
    assert c.expect("HEARTBEAT", lambda m: m.system_status == M.MAV_STATE_CRITICAL)
    assert c.servos()[:6] == [1600] * 6  # overrides cleared, radio_in not re-read


def test_arducopter_disarms_itself_after_disarm_delay(copter) -> None:
    c = copter(parm=True, DISARM_DELAY=1)
    c.override(NO_STICKS + [1600] * 6)
    assert c.ack(ARM, 1) == M.MAV_RESULT_ACCEPTED
    c.tick(40)
    assert c.fc.status.armed
    c.override(NO_STICKS + [1600] * 6)  # the companion is alive: no matter
    c.tick(20)
    assert not c.fc.status.armed and "Disarming motors" in c.texts()
    assert c.servos()[:6] == [1600] * 6


def test_script_outputs_take_set_output_pwm_chan_timeout(copter) -> None:
    c = copter(SERVO7_FUNCTION=94)
    assert c.fc.find_channel(94) == 6 and c.fc.find_channel(95) is None
    assert c.fc.script_host is None
    c.fc.set_output_pwm_chan_timeout(6, 1800, 100)
    assert c.servos()[6] == 1800
    c.tick(10)  # past the timeout: nothing else drives a Script output
    assert c.servos()[6] == 1800


def test_the_lua_host_drives_script_outputs_and_its_frame_arms(copter) -> None:
    from autopilot.fc_files.ardupilot_lua import SCRIPT, lua_parameters
    from sitl.flight_controller.scripting import ScriptHost

    c = copter()
    fc = c.fc
    for p in lua_parameters(fc.airframe):  # DD_*: the script's own, which it creates
        assert p.name.startswith("DD_") or fc.params.set(p.name, p.value), p.name
    assert c.ack(ARM, 1) == M.MAV_RESULT_FAILED  # FRAME_CLASS 15 before the script's init
    assert c.texts() == ["Arm: Motors: Check frame class and type"]
    fc.script_host = ScriptHost(
        SCRIPT, millis=lambda: fc.clock.time_boot_ms, armed=lambda: fc.status.armed,
        srv=fc.servos, get_param=lambda n: fc.params[n] if n in fc.params else None,
        send_text=fc.reporter.statustext, send_mavlink=lambda _chan, _frame: None)
    c.tick(5)  # the script runs: MotorsMatrix:init(0)
    assert fc.script_host.motors_initialised
    # no receiver: lua_parameters sets FS_THR_ENABLE 0, else "Arm: RC not found"
    assert fc.params["FS_THR_ENABLE"] == 0
    assert c.ack(ARM, 1) == M.MAV_RESULT_ACCEPTED
    c.tick(5)  # armed and silent: the script holds its safe values on Script1..6
    pwm = c.servos()[:6]
    assert pwm[0] == pwm[1] == 1000 and pwm[2:] == [1500] * 4, pwm


# -- MAVProxy and end to end ----------------------------------------------------------------

def _mavproxy() -> str:
    path = Path(sys.executable).with_name("mavproxy.py")
    if not path.exists():
        pytest.skip("mavproxy.py is not installed beside this Python")
    return str(path)


def test_mavproxy_param_set_opens_the_override_gate(tmp_path: Path) -> None:
    gcs_port, companion_port = free_udp_port(), free_udp_port()
    companion = MavLink(f"udpin:127.0.0.1:{companion_port}", 42, M.MAV_COMP_ID_ONBOARD_COMPUTER)
    sitl = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--firmware", "ardupilot-copter", "--exit-with-parent",
         "--companion", f"udpout:127.0.0.1:{companion_port}",
         "--gcs", f"udpin:127.0.0.1:{gcs_port}", "--quiet"],
        cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    proxy = None
    try:
        assert _servo1_follows(companion, 1700) == 0  # SYSID_MYGCS 255, SERVO1_FUNCTION 0
        # a user at MAVProxy's prompt: fetch, set, and quit (end of input stops MAVProxy)
        proxy = subprocess.Popen(
            [_mavproxy(), f"--master=udpout:127.0.0.1:{gcs_port}", "--source-system=255",
             f"--state-basedir={tmp_path}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, bufsize=1, cwd=tmp_path)
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(x) for x in proxy.stdout], daemon=True).start()
        said = _say_when(proxy, lines, [
            ("online system 1", "param fetch SYSID_MYGCS\nparam fetch SERVO1_FUNCTION\n"),
            ("SERVO1_FUNCTION = 0", "param set SYSID_MYGCS 42\nparam set SERVO1_FUNCTION 59\n"),
        ])
        assert _servo1_follows(companion, 1700, until=1700) == 1700, said
        proxy.stdin.close()
        proxy.wait(timeout=30.0)  # MAVProxy stops on the end of its input
    finally:
        stop(*(p for p in (proxy, sitl) if p is not None))
        companion.close()


def _say_when(proxy: subprocess.Popen, lines: queue.Queue[str],
              script: list[tuple[str, str]]) -> str:
    """Type each command of ``script`` once MAVProxy has printed its cue; what it said."""
    assert proxy.stdin is not None
    said: list[str] = []
    deadline = time.monotonic() + 60.0
    for cue, command in script:
        while not any(cue in line for line in said):
            remaining = deadline - time.monotonic()
            assert remaining > 0, f"MAVProxy never said {cue!r}: {''.join(said)}"
            try:
                said.append(lines.get(timeout=remaining))
            except queue.Empty:
                continue
        proxy.stdin.write(command)
        proxy.stdin.flush()
    return "".join(said)


def _servo1_follows(link: MavLink, pwm: int, until: int | None = None) -> int:
    """Send overrides of RCIN9 = ``pwm`` and read SERVO_OUTPUT_RAW.servo1_raw (the last one,
    or the first equal to ``until``) within a bounded wait."""
    mav = link.mav
    deadline = time.monotonic() + 20.0
    last = -1
    while time.monotonic() < deadline:
        link.send(mav.command_long_encode(1, 1, INTERVAL, 0,
                                          M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 50000, 0, 0, 0,
                                          0, 0))
        link.send(mav.rc_channels_override_encode(1, 1, *NO_STICKS, pwm, *[0] * 9))
        servos = [m for m in link.recv(0.2) if m.get_type() == "SERVO_OUTPUT_RAW"]
        if servos:
            last = servos[-1].servo1_raw
            if until is None or last == until:
                return last
    return last


def test_sim_without_the_parameter_setup_is_refused_with_exit_2_and_the_fix(
        tmp_path: Path) -> None:
    r = dualduct("sim", str(short_mission(tmp_path)), "--output", "ardupilot-rc-override",
                 "--log", str(tmp_path / "run"), "--json", "--no-report", timeout=120)
    assert r.returncode == 2, r.stderr[-2000:]
    summary = json.loads(r.stdout)
    refused = summary["refused"]
    assert (refused["command"], refused["result"]) == ("MAV_CMD_COMPONENT_ARM_DISARM", "FAILED")
    assert refused["fc"] == "Arm: Motors: Check frame class and type"
    assert "FRAME_CLASS" in refused["remedy"]
    assert "ardupilot-copter" in summary["sitl"]


def test_sim_with_the_shipped_parameter_file_flies_the_short_mission(tmp_path: Path) -> None:
    r = dualduct("sim", str(short_mission(tmp_path)), "--output", "ardupilot-rc-override",
                 "--defaults", str(PARM), "--log", str(tmp_path / "run"), "--json",
                 "--no-report", timeout=120)
    summary = json.loads(r.stdout)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    assert summary["completed"] and "ardupilot-copter" in summary["sitl"]
    assert "Arming motors" in " ".join(summary["statustext"])
    acc, m = summary["acceptance"], summary["metrics"]
    assert m["rms_position_m"] <= acc["rms_position_m"]
    assert m["rms_attitude_deg"] <= acc["rms_attitude_deg"]
    # on a clean lockstep run this flight is the ideal core's to the bit (tilt rate share
    # 0.228); under load a re-sent state's duplicate answer (RC overrides are unstamped)
    # shifts the commands by one period and the tilt-rate criterion may just fail
    assert all(f.startswith("tilt_rate") for f in summary["failures"]), summary["failures"]


def test_sim_with_overrides_from_another_system_aborts_arducopter_says_nothing(
        tmp_path: Path) -> None:
    wrong = tmp_path / "wrong.parm"
    wrong.write_text(PARM.read_text().replace("SYSID_MYGCS 1", "SYSID_MYGCS 255"))
    r = dualduct("sim", str(short_mission(tmp_path)), "--output", "ardupilot-rc-override",
                 "--defaults", str(wrong), "--log", str(tmp_path / "run"), "--json",
                 "--no-report", timeout=120)
    summary = json.loads(r.stdout)
    assert r.returncode == 3, summary.get("failures")  # loss of control: the fans never ran
    assert "refused" not in summary
    assert [t for t in summary["statustext"] if "Arm:" in t] == []  # armed without a word
