"""ArduPilot's Lua path: the shipped ``dualduct.lua`` and the parameters it needs.

:data:`SCRIPT` is the file, byte for byte what the SITL runs and what ``dualduct firmware
ardupilot-lua`` copies to the SD card's ``APM/scripts/``. :func:`lua_parameters` is the
parameter list for an airframe, each with why (the script's header has the sources).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from autopilot.vehicle.airframe import Airframe

SCRIPT = Path(__file__).parent / "ardupilot" / "dualduct.lua"
SCRIPT_FUNCTIONS = (94, 95, 96, 97, 98, 99)  # SERVOn_FUNCTION Script1..6, the outputs' order
FRAME_CLASS_SCRIPTING_MATRIX = 15
COMPANION_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER, the autopilot's component id
TIMEOUT_MS = 20  # DD_TIMEOUT_MS default: five periods of the 250 Hz control loop


@dataclass(frozen=True)
class Parameter:
    """One ArduPilot parameter to set."""

    name: str
    value: float
    why: str


def lua_parameters(airframe: Airframe, companion_system: int = 1,
                   companion_component: int = COMPANION_COMPONENT,
                   timeout_ms: int = TIMEOUT_MS) -> list[Parameter]:
    """The parameters ``dualduct.lua`` needs on ArduCopter 4.4+ for ``airframe``.

    Parameters
    ----------
    airframe : Airframe
        Its ``outputs:`` give the channels, in the order Script1..6, and their PWM range.
    companion_system, companion_component : int
        The autopilot's MAVLink ids (``dualduct fly --system-id``, component 191).
    timeout_ms : int
        Command timeout of the script [ms].

    Returns
    -------
    list of Parameter
    """
    out = [
        Parameter("SCR_ENABLE", 1, "Lua scripting on (reboot after)"),
        Parameter("SCR_HEAP_SIZE", 204800, "scripting heap [bytes]: the script and the Lua "
                  "state took under 100 kB in the SITL's interpreter"),
        Parameter("SCR_VM_I_COUNT", 20000, "VM instructions per run: the load took 6909 and a "
                  "run with 5 queued commands 5031 in the SITL's interpreter (default 10000)"),
        Parameter("FRAME_CLASS", FRAME_CLASS_SCRIPTING_MATRIX, "scripting matrix: the script's "
                  "MotorsMatrix:init(0) lets Copter arm with no motors to mix (reboot after)"),
        Parameter("FS_THR_ENABLE", 0, "no RC receiver on this vehicle: with the throttle "
                  "failsafe on ArduCopter refuses to arm ('Arm: RC not found')"),
        Parameter("DISARM_DELAY", 0, "no auto-disarm: Copter sees no motors and would take the "
                  "vehicle for landed with throttle low (Copter::auto_disarm_check)"),
    ]
    for fn, ch in zip(SCRIPT_FUNCTIONS, airframe.outputs, strict=True):
        n = ch.channel
        out += [
            Parameter(f"SERVO{n}_FUNCTION", fn, f"Script{fn - 93}: {ch.function}"),
            Parameter(f"SERVO{n}_MIN", ch.pwm_min, f"{ch.function} PWM at normalised "
                      f"{'0' if fn < 96 else '-1'} [us]"),
            Parameter(f"SERVO{n}_MAX", ch.pwm_max, f"{ch.function} PWM at normalised 1 [us]"),
            Parameter(f"SERVO{n}_TRIM", ch.pwm_trim, f"{ch.function} PWM at normalised 0 [us]"),
            Parameter(f"SERVO{n}_REVERSED", int(ch.reversed), f"{ch.function} reversed"),
        ]
    out += [
        Parameter("DD_SYSID", companion_system, "the companion's system id (script parameter)"),
        Parameter("DD_COMPID", companion_component, "the companion's component id"),
        Parameter("DD_TIMEOUT_MS", timeout_ms, "command timeout [ms]: then thrust minimum, "
                  "tilts trim; also the outputs' override timeout if the script dies"),
    ]
    return out


PARAM_FILE = "dualduct.param"  # written beside scripts/ by install()


def install(out: Path, airframe: Airframe, companion_system: int = 1,
            timeout_ms: int = TIMEOUT_MS) -> list[Parameter]:
    """Copy ``dualduct.lua`` into ``out/scripts/`` (the SD card's APM/scripts/ layout) and
    write the parameters it needs to ``out/dualduct.param`` (``NAME VALUE`` lines with their
    reasons as comments, loadable with MAVProxy ``param load``); returns the parameters.

    Raises
    ------
    OSError
        ``out`` cannot be written.
    """
    params = lua_parameters(airframe, companion_system, timeout_ms=timeout_ms)
    scripts = out / "scripts"
    scripts.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(SCRIPT, scripts / SCRIPT.name)
    (out / PARAM_FILE).write_text("".join(f"# {p.why}\n{p.name} {p.value:g}\n"
                                          for p in params))
    return params


def boot_parameters(params: list[Parameter]) -> str:
    """The parameter file a flight controller boots with: the script's own DD_* left out
    (they exist only once the script has run and created them, at their defaults)."""
    return "".join(f"{p.name} {p.value:g}\n" for p in params if not p.name.startswith("DD_"))
