"""Where one 4 ms lockstep control period goes: each piece of work of both processes, timed.

Run: ``python benchmarks/bench_period.py [--periods N]``. Prints one JSON line, then a table.
Each piece is what one period of ``dualduct sim mission_files/pitch_hover_30.yaml`` does on
that side, on the objects the flight uses (the mission's plant, controller and trajectory, the
links' lean codec and tlog writers), timed in this one process without sockets: the median over
``N`` periods [us]. The lockstep run's period (``bench_lockstep.py``) is their sum plus the two
UDP hand-overs (``udp_ping_pong_us``) and the loops' own bookkeeping.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.control.laws import make_controller  # noqa: E402 - after the checkout's path
from autopilot.control.model import ControlModel  # noqa: E402
from autopilot.flight.publish import reference_messages  # noqa: E402
from autopilot.flight.step import FlightLog, control_step  # noqa: E402
from autopilot.link.state_input import StateAssembler  # noqa: E402
from autopilot.mission.schema import load_mission  # noqa: E402
from autopilot.vehicle.actuators import denormalize  # noqa: E402
from autopilot.wire.codec import LeanCodec  # noqa: E402
from autopilot.wire.dialect import mavlink  # noqa: E402
from autopilot.wire.output_profiles import output_profile  # noqa: E402
from autopilot.wire.tlog_writer import TlogWriter  # noqa: E402
from sitl.flight_controller.intake import ActuatorAcceptance  # noqa: E402
from sitl.plant import Plant  # noqa: E402
from sitl.scenario import SimConfig  # noqa: E402

M = mavlink
MISSION = ROOT / "mission_files" / "pitch_hover_30.yaml"
STEPS_PER_PERIOD = 4  # 1 kHz physics, 250 Hz control


def _timed(pieces: dict[str, Callable[[], object]], periods: int) -> dict[str, float]:
    """Median [us] of each piece, the pieces run in turn once per period."""
    times: dict[str, list[float]] = {name: [] for name in pieces}
    clock = time.perf_counter_ns
    for _ in range(periods):
        for name, piece in pieces.items():
            t0 = clock()
            piece()
            times[name].append((clock() - t0) / 1000.0)
    return {name: statistics.median(v) for name, v in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=5000)
    args = parser.parse_args()
    mission = load_mission(MISSION)
    airframe = mission.airframe
    plant = Plant(airframe, SimConfig.from_mission(MISSION), seed=mission.seed)
    sitl_mav, ap_mav = M.MAVLink(None, 1, 1), M.MAVLink(None, 1, 191)
    sitl_mav.robust_parsing = ap_mav.robust_parsing = True
    sitl_codec, ap_codec = LeanCodec(sitl_mav), LeanCodec(ap_mav)
    profile = output_profile("actuator-target", airframe, 1, 1)
    acceptance = ActuatorAcceptance(airframe)
    assembler = StateAssembler(1, 1)
    controller = make_controller(mission.controller, ControlModel(airframe))
    flight_log = FlightLog()
    box: dict[str, object] = {"ms": 0}  # what one piece hands the next

    with tempfile.TemporaryDirectory() as tmp:
        sitl_tlog, ap_tlog = TlogWriter(Path(tmp) / "s.tlog"), TlogWriter(Path(tmp) / "a.tlog")

        def state_messages() -> None:  # SITL: measure, build ATTITUDE + LOCAL_POSITION_NED
            m = plant.measure()
            box["ms"] = ms = int(box["ms"]) + 4  # type: ignore[call-overload]
            box["state"] = (M.MAVLink_attitude_message(ms, *m.attitude, *m.rates),
                            M.MAVLink_local_position_ned_message(ms, *m.position, *m.velocity))

        def pack_state() -> None:  # SITL: pack, log (and queue) the two
            data = b""
            for msg in box["state"]:  # type: ignore[attr-defined]
                buf = sitl_codec.pack(msg)
                sitl_tlog.write(buf)
                data += buf
            box["datagram"] = data

        def parse_state() -> None:  # autopilot: one datagram, logged
            msgs = ap_codec.parse(box["datagram"])  # type: ignore[arg-type]
            now = time.time()
            for m in msgs:
                ap_tlog.write(m.get_msgbuf(), now)
            box["msgs"] = msgs

        def assemble() -> None:
            for m in box["msgs"]:  # type: ignore[attr-defined]
                state = assembler.add(m)
            box["vstate"] = state

        def control() -> None:
            state = box["vstate"]
            ref = mission.trajectory.update(state.t)  # type: ignore[attr-defined]
            controls, out, _ = control_step(controller, airframe, state.t, state,  # type: ignore
                                            ref, flight_log)
            box["step"] = (state, ref, out, controls)

        def references() -> None:  # autopilot: build, pack and log the four (not sent)
            state, ref, out, _ = box["step"]  # type: ignore[misc]
            for msg in reference_messages(state.t, ref, out, airframe):
                ap_tlog.write(ap_codec.pack(msg))

        def command() -> None:  # autopilot: encode, pack, log
            state, _, _, controls = box["step"]  # type: ignore[misc]
            msg = profile.encode(ap_mav, controls, int(round(state.t * 1e6)))
            buf = ap_codec.pack(msg)
            ap_tlog.write(buf)
            box["command"] = buf

        def parse_command() -> None:  # SITL: parse, log, accept
            (msg,) = sitl_codec.parse(box["command"])  # type: ignore[arg-type]
            sitl_tlog.write(msg.get_msgbuf(), time.time())
            box["setpoint"] = acceptance.from_message(msg)

        def apply_and_step() -> None:  # SITL: the command to the actuators, 4 physics steps
            plant.set_command(denormalize(box["setpoint"].controls, airframe))  # type: ignore
            plant.step(STEPS_PER_PERIOD)

        sitl_pieces = {"plant: 4 x 1 ms RK4 and actuators": apply_and_step,
                       "sensors + state messages built": state_messages,
                       "state messages packed + logged": pack_state,
                       "command parsed + logged + accepted": parse_command}
        ap_pieces = {"state parsed + logged": parse_state, "state assembled": assemble,
                     "control step (trajectory, law, allocation)": control,
                     "reference messages built + packed + logged": references,
                     "command encoded + packed + logged": command}
        order = ["sensors + state messages built", "state messages packed + logged"]
        pieces = {k: sitl_pieces[k] for k in order}
        pieces.update(ap_pieces)
        pieces["command parsed + logged + accepted"] = parse_command
        pieces["plant: 4 x 1 ms RK4 and actuators"] = apply_and_step
        for _ in range(200):  # warm up: caches, the first allocations
            for piece in pieces.values():
                piece()
        medians = _timed(pieces, args.periods)
        sitl_tlog.close()
        ap_tlog.close()
    sitl = {k: round(medians[k], 1) for k in sitl_pieces}
    ap = {k: round(medians[k], 1) for k in ap_pieces}
    print(json.dumps({"benchmark": "period_breakdown", "unit": "us", "periods": args.periods,
                      "sitl": sitl, "autopilot": ap, "sitl_total": round(sum(sitl.values()), 1),
                      "autopilot_total": round(sum(ap.values()), 1)}))
    for side, part in (("SITL", sitl), ("autopilot", ap)):
        for name, us in part.items():
            print(f"{side:9s}  {name:44s} {us:6.1f} us")
        print(f"{side:9s}  {'total':44s} {sum(part.values()):6.1f} us")


if __name__ == "__main__":
    main()
