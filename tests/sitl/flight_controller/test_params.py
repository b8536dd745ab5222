"""The SITL's parameter table and the PARAM protocol (sitl/flight_controller/params.py)."""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.params import (
    Parameter,
    ParameterTable,
    decode_value,
    encode_value,
    int_type,
)

M = mavlink
INT32 = int_type("int32")


def table(encoding: str = "bytewise") -> ParameterTable:
    return ParameterTable([Parameter("COM_OF_LOSS_T", 1.0, minimum=0.0, maximum=60.0),
                           Parameter("SYSID_MYGCS", 255, int_type("int16"), 1, 255),
                           Parameter("PWM_MAIN_FUNC1", 301, INT32, 0, 2000)], encoding)


def answers(t: ParameterTable, msg: Any) -> list[Any]:
    out: list[Any] = []
    assert t.handle(msg, out.append)
    return out


def param_set(name: str, wire: float, ptype: int) -> Any:
    return M.MAVLink_param_set_message(1, 1, name.encode(), wire, ptype)


def test_request_list_sends_every_parameter_with_count_and_index() -> None:
    t = table()
    got = answers(t, M.MAVLink_param_request_list_message(1, 1))
    assert [m.param_id for m in got] == t.names()
    assert [m.param_index for m in got] == [0, 1, 2]
    assert {m.param_count for m in got} == {3}


def test_read_by_name_and_by_index() -> None:
    t = table()
    by_name = answers(t, M.MAVLink_param_request_read_message(1, 1, b"SYSID_MYGCS", -1))
    by_index = answers(t, M.MAVLink_param_request_read_message(1, 1, b"", 1))
    assert by_name[0].param_id == by_index[0].param_id == "SYSID_MYGCS"
    assert answers(t, M.MAVLink_param_request_read_message(1, 1, b"NOPE", -1)) == []


def test_px4_integers_travel_bytewise_and_ardupilot_c_cast() -> None:
    px4 = answers(table("bytewise"), M.MAVLink_param_request_read_message(1, 1, b"", 2))[0]
    apm = answers(table("c_cast"), M.MAVLink_param_request_read_message(1, 1, b"", 2))[0]
    assert struct.unpack("<i", struct.pack("<f", px4.param_value))[0] == 301
    assert apm.param_value == 301.0


@pytest.mark.parametrize("encoding", ["bytewise", "c_cast"])
def test_set_stores_runs_hooks_and_answers_the_new_value(encoding: str) -> None:
    t = table(encoding)
    seen: list[float] = []
    t.on_change("SYSID_MYGCS", seen.append)
    wire = encode_value(42, int_type("int16"), encoding)
    got = answers(t, param_set("SYSID_MYGCS", wire, int_type("int16")))
    assert t["SYSID_MYGCS"] == 42 and seen == [42]
    assert decode_value(got[0].param_value, got[0].param_type, encoding) == 42


def test_a_set_out_of_range_keeps_the_value_and_answers_it() -> None:
    t = table()
    got = answers(t, param_set("COM_OF_LOSS_T", 61.0, M.MAV_PARAM_TYPE_REAL32))
    assert t["COM_OF_LOSS_T"] == 1.0 and got[0].param_value == 1.0 and t.refused == 1


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_set_is_neither_stored_nor_answered(value: float) -> None:
    t = table()
    assert answers(t, param_set("COM_OF_LOSS_T", value, M.MAV_PARAM_TYPE_REAL32)) == []
    assert t["COM_OF_LOSS_T"] == 1.0 and t.refused == 1


def test_an_unknown_name_is_not_answered() -> None:
    t = table()
    assert answers(t, param_set("NO_SUCH", 1.0, M.MAV_PARAM_TYPE_REAL32)) == []
    assert t.refused == 1


def test_a_fractional_value_for_an_integer_is_refused() -> None:
    t = table("c_cast")
    answers(t, param_set("SYSID_MYGCS", 42.5, int_type("int16")))
    assert t["SYSID_MYGCS"] == 255


def test_other_messages_are_not_parameter_messages() -> None:
    assert not table().handle(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), print)


# ints whose bytes read as a float32 NaN are left out: struct (and so pymavlink's packing) may
# quieten a signalling NaN, so no float-carried protocol keeps them
@given(st.integers(-2**31, 2**31 - 1).filter(lambda v: v & 0x7F800000 != 0x7F800000))
def test_bytewise_round_trips_every_int32_that_is_not_a_nan_pattern(value: int) -> None:
    assert decode_value(encode_value(value, INT32, "bytewise"), INT32, "bytewise") == value


def test_long_names_are_refused_at_definition() -> None:
    with pytest.raises(ValueError, match="longer than 16"):
        Parameter("A_NAME_LONGER_THAN_16", 0.0)
