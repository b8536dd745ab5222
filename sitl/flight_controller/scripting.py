"""ArduPilot's Lua scripting in the SITL: the shipped ``dualduct.lua`` run by Lua 5.3 (lupa).

:class:`ScriptHost` runs one script with ArduPilot's bindings and rules (libraries/AP_Scripting
of the stored ArduPilot master; each rule cites its file and function, [rule] ids:
docs/firmware/ardupilot.md):

* loading (lua_scripts::load_script): a syntax error is reported as ``Lua: Error: ...`` and the
  script never runs; the chunk's body is the script's first run; [AP-SCR-1]
* scheduling (lua_scripts::run_next_script): each run returns ``function, delay_ms`` and the
  function runs again ``delay_ms`` after the start of this run; returning nothing ends the
  script quietly; any other result count or types, a Lua error, or more than SCR_VM_I_COUNT
  VM instructions in one run (lua_scripts::hook, reset before every run) stop it with a
  CRITICAL ``Lua: ...`` STATUSTEXT, re-sent at DEBUG every 10 s, 10 times
  (lua_scripts::run); the error also fails the pre-arm check (AP_Scripting::arming_checks:
  ``Scripting: <error>``). A stopped script's SRV overrides are not released by anyone: they
  expire by their own timeout (SRV_Channels::set_output_pwm_chan_timeout); [AP-SCR-2, AP-SCR-3]
* memory: the scripting heap is SCR_HEAP_SIZE; here lupa's ``max_memory`` bounds the whole Lua
  state (ArduPilot's heap also holds the bindings), so an allocation beyond it fails as
  ``not enough memory``; [AP-SCR-4]
* MAVLink in (AP_Scripting::handle_message, GCS_MAVLINK::raw_packetReceived and update_receive
  in GCS_Common.cpp): frames of registered ids, addressed to this vehicle or broadcast, and
  frames with a bad CRC (passed on whatever their target) are queued with their channel and
  millis() until the queue of ``mavlink:init`` is full (ObjectBuffer::push fails: the newest is
  dropped); the script receives the ``mavlink_message_t`` structure (291 bytes, the 1-byte-sysid
  layout of ArduPilot 4.4..4.6) with the payload zero-filled beyond the wire length and the
  wire CRC in ``checksum`` (mavlink_frame_char_buffer); [AP-SCR-5]
* MAVLink out (lua_mavlink_send_chan): the payload framed as MAVLink 2 with our system and
  component ids on channel ``chan`` if ``chan`` is a GCS link. [AP-SCR-6]

The bindings and the runner are Lua, ``scripting_bindings.lua`` next to this module (package
data, loaded when the first script starts), so that their argument errors are Lua errors as on
ArduPilot. Bindings are provided with the argument checks of the generated ones (argument
count, integer representation, ranges of bindings.desc) and the names and signatures of docs.lua:
``millis``, ``arming:is_armed``, ``SRV_Channels:find_channel / set_output_pwm_chan_timeout /
set_output_scaled / set_range / set_angle / get_emergency_stop``, ``param:get / add_table /
add_param``, ``mavlink:init / register_rx_msgid / receive_chan / send_chan``,
``gcs:send_text``, ``MotorsMatrix:init``. ``millis()`` returns a ``uint32_t_ud`` modelled by a
table with ``toint``, ``tofloat``, ``+``, ``-``, ``<``, ``<=``, ``==`` (32-bit wrap). The
sandbox has the base functions, ``math``, ``string``, ``table`` and ``utf8``; ArduPilot's
``io`` and ``package`` are left out [AP-SCR-7].
"""

from __future__ import annotations

import functools
import struct
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import lupa.lua53 as lua53

from autopilot.wire.dialect import mavlink

DEFAULT_VM_STEPS = 10_000  # SCR_VM_I_COUNT default (AP_Scripting.cpp)
DEFAULT_HEAP_BYTES = 204_800  # SCR_HEAP_SIZE we ask for (the dualduct firmware command)
STRUCT_PAYLOAD = 264  # payload64[(MAVLINK_MAX_PAYLOAD_LEN + 2 + 7) / 8] bytes
STRUCT_SIGNATURE = 13  # MAVLINK_SIGNATURE_BLOCK_LEN
COMM_BUFFERS = 8  # MAVLINK_COMM_NUM_BUFFERS: send_chan's channel range
MAVLINK_IFLAG_SIGNED = 0x01  # the one incompatibility flag of ArduPilot 4.4..4.6's MAVLink
ERROR_REPRINTS = 10  # lua_scripts::run re-prints the last error 10 times ...
ERROR_REPRINT_MS = 10_000  # ... every 10 s
MAV_SEVERITY_CRITICAL, MAV_SEVERITY_DEBUG = 2, 7
FRAME_CLASS_SCRIPTING_MATRIX = 15


class ServoOutputs(Protocol):
    """What the SRV_Channels bindings drive
    (:class:`sitl.flight_controller.srv_channels.SrvChannels`)."""

    emergency_stop: bool

    def find_channel(self, function: int) -> int | None: ...
    def set_output_pwm_chan_timeout(self, chan: int, pwm: int, timeout_ms: int) -> None: ...
    def set_output_scaled(self, function: int, value: float) -> None: ...
    def set_range(self, function: int, high: int) -> None: ...
    def set_angle(self, function: int, high: int) -> None: ...


@functools.cache
def _field_offsets(cls: Any) -> dict[str, int]:
    """Byte offset of each field of a pymavlink message class in its wire payload."""
    offsets, at = {}, 0
    fmt = cls.unpacker.format.lstrip("<")
    items = []
    i = 0
    while i < len(fmt):
        j = i
        while fmt[j].isdigit():
            j += 1
        items.append(fmt[i:j + 1])
        i = j + 1
    for name, item in zip(cls.ordered_fieldnames, items, strict=True):
        offsets[name] = at
        at += struct.calcsize("<" + item)
    return offsets


def _crc(data: bytes, extra: int) -> int:
    crc = mavlink.x25crc(data)
    crc.accumulate(bytes([extra]))
    return int(crc.crc)


def frames_to_structs(data: bytes, own: tuple[int, int]) -> list[tuple[int, bytes]]:
    """The (msgid, mavlink_message_t) of each frame in ``data`` that reaches scripting.

    Parameters
    ----------
    data : bytes
        Wire bytes (one datagram: MAVLink 1 or 2 frames, anything between them is skipped).
    own : (int, int)
        Our system and component ids: the loopback and routing rules.

    Returns
    -------
    list of (int, bytes)
        Message id and its 291-byte structure, in wire order.
    """
    out: list[tuple[int, bytes]] = []
    i = 0
    while True:
        starts = [k for k in (data.find(b"\xfd", i), data.find(b"\xfe", i)) if k >= 0]
        if not starts:
            return out
        i = min(starts)
        v2 = data[i] == 0xFD
        head = 10 if v2 else 6
        if len(data) - i < head:
            return out
        n = data[i + 1]
        if v2:
            incompat, compat, seq, sysid, compid = data[i + 2:i + 7]
            if incompat & ~MAVLINK_IFLAG_SIGNED:  # mavlink_frame_char_buffer: unknown flag,
                i += 1                            # not a frame start
                continue
            msgid = int.from_bytes(data[i + 7:i + 10], "little")
            signed = bool(incompat & MAVLINK_IFLAG_SIGNED)
        else:
            incompat = compat = 0
            seq, sysid, compid, msgid = data[i + 2:i + 6]
            signed = False
        total = head + n + 2 + (STRUCT_SIGNATURE if signed else 0)
        if len(data) - i < total:
            return out
        frame = data[i:i + total]
        i += total
        cls = mavlink.mavlink_map.get(msgid)
        wire_crc = int.from_bytes(frame[head + n:head + n + 2], "little")
        ok = cls is not None and _crc(frame[1:head + n], cls.crc_extra) == wire_crc
        payload = frame[head:head + n]
        if ok and not _for_us(cls, payload, sysid, compid, own):
            continue
        header = struct.pack("<HBBBBBBB", wire_crc, data[i - total], n, incompat, compat, seq,
                             sysid, compid)
        out.append((msgid, header + msgid.to_bytes(3, "little")
                    + payload.ljust(STRUCT_PAYLOAD, b"\0") + frame[head + n:head + n + 2]
                    + frame[head + n + 2:].ljust(STRUCT_SIGNATURE, b"\0")))


def _for_us(cls: Any, payload: bytes, sysid: int, compid: int, own: tuple[int, int]) -> bool:
    """MAVLink_routing::check_and_forward: not our own loopback, targeted to us or broadcast."""
    if (sysid, compid) == own:
        return False
    offsets = _field_offsets(cls)
    full = payload.ljust(cls.unpacker.size, b"\0")  # MAVLink 2 truncates trailing zeros
    target_sys = full[offsets["target_system"]] if "target_system" in offsets else 0
    target_comp = full[offsets["target_component"]] if "target_component" in offsets else 0
    return target_sys in (0, own[0]) and (target_sys == 0 or target_comp in (0, own[1]))


# Line 1 of the file is a comment, so the chunk's line numbers are those of the bindings' text.
BINDINGS = Path(__file__).with_name("scripting_bindings.lua")

_LUA_TYPE_CODES = {"nil": 0, "boolean": 1, "number": 3, "string": 4, "table": 5, "function": 6,
                   "userdata": 7, "thread": 8}  # lua_type() codes in ArduPilot's messages


class ScriptHost:
    """One ArduPilot Lua script with ArduPilot's bindings (see the module docstring).

    Parameters
    ----------
    source : str or Path
        The script: a path to the ``.lua`` file, or its text.
    millis : callable () -> int
        The flight controller's time since boot [ms] (simulation time).
    armed : callable () -> bool
        ``arming:is_armed()``.
    srv : ServoOutputs
        The servo output stage the SRV_Channels bindings drive.
    get_param : callable (str) -> float or None
        The flight controller's parameters (SERVOn_*, FRAME_CLASS, SYSID_THISMAV, and any
        stored values of the script's own parameters, which otherwise take their defaults).
    send_text : callable (int, str) -> None
        STATUSTEXT to every GCS link (severity, text).
    send_mavlink : callable (int, bytes) -> None
        A complete MAVLink 2 frame for link ``chan``.
    system_id, component_id : int
        The flight controller's MAVLink ids.
    gcs_links : int
        How many MAVLink channels exist (``gcs().num_gcs()``): ``send_chan`` beyond them is nil.
    vm_steps : int
        SCR_VM_I_COUNT: VM instructions allowed per run (at least 1000, as ArduPilot).
    heap_bytes : int
        Memory the Lua state may take [bytes] (SCR_HEAP_SIZE).
    """

    def __init__(self, source: str | Path, *, millis: Callable[[], int],
                 armed: Callable[[], bool], srv: ServoOutputs,
                 get_param: Callable[[str], float | None], send_text: Callable[[int, str], None],
                 send_mavlink: Callable[[int, bytes], None], system_id: int = 1,
                 component_id: int = 1, gcs_links: int = 1, vm_steps: int = DEFAULT_VM_STEPS,
                 heap_bytes: int = DEFAULT_HEAP_BYTES) -> None:
        if isinstance(source, Path):
            self.script_bytes = source.read_bytes()
            self.name = f"scripts/{source.name}"
        else:
            self.script_bytes = source.encode()
            self.name = "scripts/script.lua"
        self._millis, self._armed, self._srv = millis, armed, srv
        self._get_param, self._send_text, self._send_mavlink = get_param, send_text, send_mavlink
        self._own = (system_id, component_id)
        self._gcs_links = gcs_links
        self._queue: deque[tuple[bytes, int, int]] | None = None  # rx_buffer, once init
        self._queue_size = 0
        self._accept: list[int] = []
        self._accept_size = 0
        self._tables: dict[int, str] = {}  # key -> prefix
        self._params: dict[str, float] = {}  # the script's own parameters
        self._seq = [0] * COMM_BUFFERS
        self.running = False  # scheduled to run again
        self.error: str | None = None  # the last error message, as reported after "Lua: "
        self.motors_initialised = False  # MotorsMatrix:init succeeded (motor_checks passes)
        self._error_prints = 0
        self._last_print_ms = 0
        self._lua = lua53.LuaRuntime(encoding=None, max_memory=heap_bytes,
                                     unpack_returned_tuples=True, register_eval=False,
                                     register_builtins=False)
        try:
            self._run, load = self._lua.execute(_bindings_source(), self._bindings(),
                                                max(vm_steps, 1000))
            chunk, err = load(self.script_bytes, b"@" + self.name.encode())
        except lua53.LuaError:  # lua_scripts::run: the heap cannot hold a Lua state
            self._send_text(MAV_SEVERITY_CRITICAL, "Lua: Couldn't allocate a lua state")
            return
        if chunk is None:  # lua_scripts::load_script, LUA_ERRSYNTAX
            self._fail(f"Error: {_text(err)}")
            return
        self._fn = chunk
        self._next_run_ms = self._millis() - 1  # load_script: "force the script to be stale"
        self.running = True

    @property
    def registered_ids(self) -> frozenset[int]:
        """The message ids the script registered for (mavlink:register_rx_msgid)."""
        return frozenset(self._accept)

    @property
    def arming_failure(self) -> str | None:
        """The pre-arm failure scripting reports, None when there is none."""
        return None if self.error is None else f"Scripting: {self.error}"

    def deliver(self, frame: bytes, chan: int) -> None:
        """Bytes received on MAVLink channel ``chan``; frames of registered ids get queued."""
        if self._queue is None:  # AP_Scripting::handle_message: no rx_buffer before init
            return
        for msgid, msg in frames_to_structs(bytes(frame), self._own):
            if msgid in self._accept and len(self._queue) < self._queue_size:
                self._queue.append((msg, chan, int(self._millis()) & 0xFFFFFFFF))

    def run_due(self, now_ms: int) -> None:
        """Run the script once if it is due at ``now_ms`` (the flight controller's millis)."""
        if not self.running:
            self._reprint_error(now_ms)
            return
        if now_ms < self._next_run_ms:
            return
        try:
            status, a, b = self._run(self._fn)
        except Exception as exc:  # noqa: BLE001 - a script must never stop the simulator
            status, a, b = "error", str(exc).encode(), None
        status = _text(status)
        if status == "ok":
            delay = float(b)
            self._fn = a
            # next_run_ms = start + (uint64_t)delay: a negative or NaN delay never comes due
            self._next_run_ms = now_ms + int(delay) if 0.0 <= delay < 2.0**63 else 2**64
        elif status == "done":
            self.running = False
        elif status == "overtime":
            self._fail(f"{self.name} exceeded time limit")
        elif status == "error":
            self._fail(_text(a))
        elif status == "count":
            self._fail(f"{self.name} returned bad result count ({int(a)})")
        elif status == "no_delay":
            self._fail(f"{self.name} did not return a delay (0x{_LUA_TYPE_CODES[_text(a)]})")
        else:
            self._fail(f"{self.name} did not return a function (0x{_LUA_TYPE_CODES[_text(a)]})")

    def _fail(self, message: str) -> None:
        """lua_scripts::set_and_print_new_error_message(MAV_SEVERITY_CRITICAL, ...)."""
        self.running = False
        self.error = message
        self._error_prints = 0
        self._last_print_ms = self._millis()
        self._send_text(MAV_SEVERITY_CRITICAL, f"Lua: {message}")

    def _reprint_error(self, now_ms: int) -> None:
        if (self.error is not None and self._error_prints < ERROR_REPRINTS
                and now_ms - self._last_print_ms > ERROR_REPRINT_MS):
            self._last_print_ms = now_ms
            self._error_prints += 1
            self._send_text(MAV_SEVERITY_DEBUG, f"Lua: {self.error}")

    def _bindings(self) -> Any:
        srv = self._srv

        def set_type(function: int, angle: bool, high: int) -> None:
            (srv.set_angle if angle else srv.set_range)(function, high)

        return self._lua.table_from({
            b"millis": lambda: int(self._millis()) & 0xFFFFFFFF,
            b"armed": lambda: bool(self._armed()),
            b"find_channel": srv.find_channel,
            b"set_output": srv.set_output_pwm_chan_timeout,
            b"set_scaled": srv.set_output_scaled,
            b"set_type": set_type,
            b"estop": lambda: bool(srv.emergency_stop),
            b"get_param": self._param,
            b"add_table": self._add_table,
            b"add_param": self._add_param,
            b"mavlink_init": self._mavlink_init,
            b"register": self._register,
            b"receive": self._receive,
            b"send": self._send,
            b"send_text": lambda sev, text: self._send_text(int(sev), _text(text)),
            b"motors_init": self._motors_init,
        })

    def _param(self, name: bytes) -> float | None:
        key = _text(name)
        if key in self._params:
            return self._params[key]
        value = self._get_param(key)
        return None if value is None else float(value)

    def _add_table(self, key: int, prefix: bytes, n: int) -> bool:
        """param:add_table: a table key holds one prefix (AP_Param::add_table)."""
        text = _text(prefix)
        if self._tables.setdefault(key, text) != text:
            return False
        return True

    def _add_param(self, key: int, index: int, name: bytes, default: float) -> bool:
        """param:add_param: PREFIX+NAME, at most 16 characters; a stored value wins."""
        if key not in self._tables:
            return False
        full = self._tables[key] + _text(name)
        if len(full) > 16:
            return False
        stored = self._get_param(full)
        self._params.setdefault(full, float(default) if stored is None else float(stored))
        return True

    def _mavlink_init(self, queue_size: int, num_msgs: int) -> None:
        """lua_mavlink_init: the queue and the id table are made once and kept."""
        if self._queue is None:
            self._queue, self._queue_size = deque(), queue_size
            self._accept_size = num_msgs

    def _register(self, msgid: int) -> bool | None:
        if msgid in self._accept:
            return False
        if len(self._accept) >= self._accept_size:
            return None
        self._accept.append(msgid)
        return True

    def _receive(self) -> tuple[Any, ...]:
        if self._queue is None:
            return (False, None, None)
        if not self._queue:
            return (None, None, None)
        return self._queue.popleft()

    def _send(self, chan: int, msgid: int, payload: bytes) -> int | bool | None:
        """lua_mavlink_send_chan: frame ``payload`` (max_msg_len bytes read) as MAVLink 2."""
        if chan >= self._gcs_links:
            return None
        cls = mavlink.mavlink_map.get(msgid)
        if cls is None:
            return 0
        body = bytes(payload[:cls.unpacker.size]).ljust(cls.unpacker.size, b"\0")
        body = body.rstrip(b"\0") or b"\0"  # MAVLink 2 trailing-zero truncation
        header = struct.pack("<BBBBBB", len(body), 0, 0, self._seq[chan], *self._own)
        self._seq[chan] = (self._seq[chan] + 1) & 0xFF
        data = header + msgid.to_bytes(3, "little") + body
        self._send_mavlink(chan, b"\xfd" + data + _crc(data, cls.crc_extra).to_bytes(2, "little"))
        return True

    def _motors_init(self, expected: int) -> bool:
        """AP_MotorsMatrix::init(expected): the scripting frame class, as many motors as added
        (none: add_motor_raw is not bound here)."""
        frame_class = self._get_param("FRAME_CLASS")
        self.motors_initialised = frame_class == FRAME_CLASS_SCRIPTING_MATRIX and expected == 0
        return self.motors_initialised


@functools.cache
def _bindings_source() -> bytes:
    """The text of :data:`BINDINGS` (package data), read once."""
    return BINDINGS.read_bytes()


def _text(value: Any) -> str:
    """A Lua string (bytes with encoding=None) as text."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return str(value)
