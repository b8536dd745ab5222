"""Flight-controller parameters and the MAVLink parameter protocol, as GCSs use it.

A :class:`ParameterTable` holds a firmware personality's parameters under the firmware's own
names and defaults, and answers the parameter microservice the way MAVProxy and QGroundControl
drive it (https://mavlink.io/en/services/parameter.html):

* PARAM_REQUEST_LIST: every parameter as PARAM_VALUE, with ``param_count`` and ``param_index``;
* PARAM_REQUEST_READ: one parameter, by ``param_id`` or, when ``param_index`` >= 0, by index;
* PARAM_SET: the value stored (and its hooks run), answered with the PARAM_VALUE now held. An
  unknown name or a NaN/inf value is not stored and not answered, as ArduPilot's
  ``GCS_MAVLINK::handle_param_set`` (GCS_Param.cpp: ``vp == nullptr || isnan || isinf``:
  return; newer releases send PARAM_ERROR, which this dialect lacks); PX4's
  ``MavlinkParametersManager::handle_message`` ignores an unknown name too. A value outside a
  range this table declares (the SITL's own check, not a firmware's) is not stored and
  answered with the value still held, so the GCS sees the set did not take. [AP-PRM-3, PX4-PRM-3]

Integer parameters travel in the float ``param_value``: PX4 copies the int's bytes into the
float (``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``, mavlink_parameters.cpp), ArduPilot
casts the int to float (``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST``, GCS_Param.cpp).
``encoding`` picks one [PX4-PRM-3, AP-PRM-2].
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from autopilot.wire.endpoint import mavlink

M = mavlink
ENCODINGS = ("bytewise", "c_cast")
INT_TYPES = frozenset({M.MAV_PARAM_TYPE_UINT8, M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_UINT16,
                       M.MAV_PARAM_TYPE_INT16, M.MAV_PARAM_TYPE_UINT32,
                       M.MAV_PARAM_TYPE_INT32})
_NAME_LEN = 16  # PARAM_VALUE.param_id: char[16]


@dataclass
class Parameter:
    """One parameter of the flight controller."""

    name: str  # the firmware's name, at most 16 characters
    value: float  # SI or the firmware's unit, as its documentation states
    param_type: int = M.MAV_PARAM_TYPE_REAL32  # MAV_PARAM_TYPE
    minimum: float = -math.inf
    maximum: float = math.inf
    hooks: list[Callable[[float], None]] = field(default_factory=list)  # run on every change

    def __post_init__(self) -> None:
        if len(self.name) > _NAME_LEN:
            raise ValueError(f"parameter name {self.name!r} is longer than {_NAME_LEN}")

    @property
    def integer(self) -> bool:
        """True for the integer MAV_PARAM_TYPEs."""
        return self.param_type in INT_TYPES

    def accepts(self, value: float) -> bool:
        """True when ``value`` is finite, within range and, for an integer, whole."""
        if not math.isfinite(value) or not self.minimum <= value <= self.maximum:
            return False
        return not self.integer or float(value).is_integer()


def int_type(kind: str = "int32") -> int:
    """The MAV_PARAM_TYPE of an integer kind: ``int8``, ``uint8``, ``int16``, ... ``int32``."""
    return {"uint8": M.MAV_PARAM_TYPE_UINT8, "int8": M.MAV_PARAM_TYPE_INT8,
            "uint16": M.MAV_PARAM_TYPE_UINT16, "int16": M.MAV_PARAM_TYPE_INT16,
            "uint32": M.MAV_PARAM_TYPE_UINT32, "int32": M.MAV_PARAM_TYPE_INT32}[kind]


def encode_value(value: float, param_type: int, encoding: str) -> float:
    """The float ``param_value`` carrying ``value`` of ``param_type`` under ``encoding``."""
    if param_type not in INT_TYPES or encoding == "c_cast":
        return float(value)
    fmt = "<I" if param_type == M.MAV_PARAM_TYPE_UINT32 else "<i"
    return float(struct.unpack("<f", struct.pack(fmt, int(value)))[0])


def decode_value(wire: float, param_type: int, encoding: str) -> float:
    """The value a received ``param_value`` of ``param_type`` means under ``encoding``."""
    if param_type not in INT_TYPES or encoding == "c_cast":
        return float(wire)
    fmt = "<I" if param_type == M.MAV_PARAM_TYPE_UINT32 else "<i"
    return float(struct.unpack(fmt, struct.pack("<f", wire))[0])


class ParameterTable:
    """The parameters of one flight controller, in a stable order, with the PARAM protocol.

    Parameters
    ----------
    params : iterable of Parameter
        In the order PARAM_REQUEST_LIST sends them (their ``param_index``).
    encoding : str
        ``bytewise`` (PX4) or ``c_cast`` (ArduPilot): how integers travel.
    """

    def __init__(self, params: Iterable[Parameter] = (), encoding: str = "bytewise") -> None:
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
        self.encoding = encoding
        self._params: dict[str, Parameter] = {}
        for p in params:
            self.add(p)
        self.refused = 0  # PARAM_SETs not stored: unknown name, non-finite, out of range

    def add(self, param: Parameter) -> Parameter:
        """Add (or replace) a parameter; returns it."""
        self._params[param.name] = param
        return param

    def __contains__(self, name: str) -> bool:
        return name in self._params

    def __getitem__(self, name: str) -> float:
        return self._params[name].value

    def names(self) -> list[str]:
        """The parameter names in ``param_index`` order."""
        return list(self._params)

    def on_change(self, name: str, hook: Callable[[float], None]) -> None:
        """Run ``hook(value)`` whenever ``name`` changes."""
        self._params[name].hooks.append(hook)

    def set(self, name: str, value: float) -> bool:
        """Store ``value`` when the parameter exists and accepts it; True when stored."""
        param = self._params.get(name)
        if param is None or not param.accepts(value):
            self.refused += 1
            return False
        changed = param.value != value
        param.value = float(value)
        if changed:
            for hook in param.hooks:
                hook(param.value)
        return True

    # -- the protocol ---------------------------------------------------------------------

    def handle(self, msg: Any, send: Callable[[Any], None]) -> bool:
        """Answer a PARAM_REQUEST_LIST, PARAM_REQUEST_READ or PARAM_SET addressed to us.

        Parameters
        ----------
        msg : pymavlink message
            Already checked to be addressed to this flight controller.
        send : callable
            Sends one PARAM_VALUE on the link the request came on.

        Returns
        -------
        bool
            True when ``msg`` was a parameter message.
        """
        mtype = msg.get_type()
        if mtype == "PARAM_REQUEST_LIST":
            for i in range(len(self._params)):
                send(self.value_message(i))
        elif mtype == "PARAM_REQUEST_READ":
            index = msg.param_index
            if index < 0:
                index = self.index(_param_name(msg.param_id))
            if index is not None and 0 <= index < len(self._params):
                send(self.value_message(index))
        elif mtype == "PARAM_SET":
            name = _param_name(msg.param_id)
            param = self._params.get(name)
            if param is None:
                self.refused += 1
                return True
            value = decode_value(msg.param_value, param.param_type, self.encoding)
            if not math.isfinite(value):
                self.refused += 1
                return True
            self.set(name, value)
            send(self.value_message(self.names().index(name)))
        else:
            return False
        return True

    def index(self, name: str) -> int | None:
        """The ``param_index`` of ``name``, or None."""
        try:
            return self.names().index(name)
        except ValueError:
            return None

    def value_message(self, index: int) -> Any:
        """PARAM_VALUE of the parameter at ``index``."""
        param = list(self._params.values())[index]
        wire = encode_value(param.value, param.param_type, self.encoding)
        return M.MAVLink_param_value_message(param.name.encode(), wire, param.param_type,
                                             len(self._params), index)


def _param_name(raw: Any) -> str:
    """A param_id as text: pymavlink gives str (bytes on some versions), NUL-padded."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]
