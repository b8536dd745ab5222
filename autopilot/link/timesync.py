"""The flight controller's clock as the autopilot knows it, and the age of each state.

A state's age is how old its measurement is when it reaches the controller: the flight
controller's clock at reception minus the sample stamp (``time_boot_ms`` of its ATTITUDE; PX4
stamps estimator topics with their sample time, docs/firmware/px4.md PX4-ST-1, ArduPilot with
the send time, AP-ST-1, so there the age is the link's alone).

The FC's clock at reception of a read (:meth:`FcClock.read`, one ``recv`` of the link):

* publication-stamped FC times heard in that read: SERVO_OUTPUT_RAW / ACTUATOR_OUTPUT_STATUS
  ``time_usec``, SYSTEM_TIME ``time_boot_ms``, the ts1 of the FC's own TIMESYNC request
  (PX4-TS-3, AP-TS-4) and, in real time, the tc1 of the answer to ours. They were stamped
  when the FC sent them, so the FC's clock is at least the newest of them.
* Real time: plus our clock synced to the FC's by TIMESYNC round trips, the way PX4's
  ``Timesync`` syncs the companion's (PX4-TS-4, :class:`OffsetFilter`): requests at
  :data:`REQUEST_RATE_HZ` (MAVROS' ``timesync_rate`` default; MAVSDK sends one every 5 s),
  each sent as soon as a read brought the FC's messages,
  offset = tc1 - (ts1 + t_now) / 2 for each answer, samples with a round trip of
  :data:`MAX_RTT_NS` or more rejected, the rest smoothed. FC now = max(our clock + offset,
  the newest publication stamp of the read). Without an answer yet (an FC that offers no
  TIMESYNC): the newest publication stamp ever heard, advanced by our clock since.
* Lockstep (a simulator that waits for our answer; its clock is not the wall clock's, so no
  round trip means anything and no request is sent): the newest publication stamp of the
  read, which is the state's own publication (``dualduct sim`` asks the servo feedback at the
  control rate: one ACTUATOR_OUTPUT_STATUS in every state's datagram). A read without one
  keeps the last age measured: between publication stamps the FC's clock runs with the state
  stream. TIMESYNC answers are not used here (none are asked; the SITL answers between ticks).

The age (:meth:`FcClock.age_s`) is the attitude sample's: the position is extrapolated to the
attitude's stamp (:mod:`autopilot.link.state_input`). When the position sample is more than
:data:`POSITION_SPREAD_S` older, its age (the larger) is taken: that much extrapolation is
not a measurement of the attitude's time. No FC time at all: 0 (unknown), counted. The age is
clamped to [0, :data:`MAX_AGE_S`]; out-of-range values are counted, never NaN.

The autopilot does not answer the FC's own TIMESYNC requests (MAVROS does): it sends the FC
nothing stamped with its own clock that the FC would convert, and their ts1 serves here as a
publication stamp.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter, OrderedDict
from collections.abc import Callable, Iterable
from typing import Any

from autopilot.types import VehicleState
from autopilot.wire.dialect import mavlink

M = mavlink
REQUEST_RATE_HZ = 10.0  # Hz of our TIMESYNC requests (real time): MAVROS' default
MAX_AGE_S = 1.0  # s, the largest age reported; beyond it a clock is wrong, not the state old
POSITION_SPREAD_S = 0.02  # s: a position this much older than the attitude gives the age
IMPLAUSIBLE_AHEAD_S = 10.0  # s: a stamp this far ahead of the states is another clock's
# PX4-TS-4: src/lib/timesync/Timesync.hpp
MAX_RTT_NS = 10_000_000  # MAX_RTT_SAMPLE 10 ms
MAX_DEVIATION_NS = 100_000_000  # MAX_DEVIATION_SAMPLE 100 ms
MAX_CONSECUTIVE_HIGH_DEVIATION = 10
CONVERGENCE_WINDOW = 500
ALPHA_GAIN_INITIAL = BETA_GAIN_INITIAL = 0.05
ALPHA_GAIN_FINAL = BETA_GAIN_FINAL = 0.003
_OUTSTANDING = 16  # our requests remembered for their answers
_USEC_WRAP = 2 ** 32  # SERVO_OUTPUT_RAW.time_usec is a uint32


class OffsetFilter:
    """PX4's clock-offset filter (PX4-TS-4, ``Timesync::update`` / ``add_sample``): double
    exponential smoothing of the offset and its drift, gains from
    :data:`ALPHA_GAIN_INITIAL` to :data:`ALPHA_GAIN_FINAL` along a sigmoid over
    :data:`CONVERGENCE_WINDOW` samples; once converged, a sample more than
    :data:`MAX_DEVIATION_NS` off is not used, and more than
    :data:`MAX_CONSECUTIVE_HIGH_DEVIATION` of them in a row reset the filter (a clock jump).
    The offset is the FC's clock minus ours [ns]; PX4 keeps the opposite sign."""

    def __init__(self) -> None:
        self.resets = 0
        self.deviations = 0  # samples not used for their deviation
        self._reset()

    def _reset(self) -> None:
        self.sequence = 0  # samples used since the last reset
        self.offset_ns = 0.0
        self._skew = 0.0
        self._high_deviation = 0

    @property
    def synced(self) -> bool:
        """At least one sample: the offset is an estimate (PX4 waits for convergence to
        convert stamps; an age wants the best guess from the first round trip)."""
        return self.sequence > 0

    @property
    def converged(self) -> bool:
        """``Timesync::sync_converged``: :data:`CONVERGENCE_WINDOW` samples used."""
        return self.sequence >= CONVERGENCE_WINDOW

    def update(self, offset_ns: float) -> bool:
        """Take one offset sample [ns]; True when it was used."""
        if self.converged and abs(self.offset_ns - offset_ns) > MAX_DEVIATION_NS:
            self.deviations += 1
            self._high_deviation += 1
            if self._high_deviation > MAX_CONSECUTIVE_HIGH_DEVIATION:
                self.resets += 1
                self._reset()
            return False
        if self.converged:
            alpha, beta = ALPHA_GAIN_FINAL, BETA_GAIN_FINAL
        else:
            progress = self.sequence / CONVERGENCE_WINDOW
            p = 1.0 - math.exp(0.5 * (1.0 - 1.0 / (1.0 - progress)))
            alpha = p * ALPHA_GAIN_FINAL + (1.0 - p) * ALPHA_GAIN_INITIAL
            beta = p * BETA_GAIN_FINAL + (1.0 - p) * BETA_GAIN_INITIAL
        previous = self.offset_ns
        if self.sequence == 0:
            self.offset_ns = float(offset_ns)
        else:
            self.offset_ns = alpha * offset_ns + (1.0 - alpha) * (self.offset_ns + self._skew)
            self._skew = beta * (self.offset_ns - previous) + (1.0 - beta) * self._skew
        self.sequence += 1
        self._high_deviation = 0
        return True


def _int_field(msg: Any, name: str) -> int | None:
    """An integer field, None when it is not one (a hostile or broken message)."""
    value = getattr(msg, name, None)
    return value if isinstance(value, int) and not isinstance(value, bool) else None


class FcClock:
    """The flight controller's clock at each read, and the ages of the states in it.

    Parameters
    ----------
    lockstep : bool
        The FC is a lockstep simulator (its clock is not the wall clock's: no round trips).
    source : (int, int)
        The FC's system and component: only its messages carry its clock.
    """

    def __init__(self, lockstep: bool, source: tuple[int, int] = (1, 1)) -> None:
        self.lockstep = lockstep
        self.source = source
        self.filter = OffsetFilter()
        self.rejected: Counter[str] = Counter()  # FC times not used (answers, stamps), why
        self.clamped: Counter[str] = Counter()  # ages out of [0, MAX_AGE_S] or unknown
        self.requests = 0
        self._outstanding: OrderedDict[int, None] = OrderedDict()  # ts1 of our requests
        self._next_request_s = 0.0
        self._read_ns = 0  # our clock at the current read [ns]
        self._read_pub: int | None = None  # newest publication stamp of the read [us]
        self._last_pub: tuple[int, int] | None = None  # (FC us, our ns): the last read's
        self._state_us: int | None = None  # the last state's stamp [us]
        self._held_us: int | None = None  # lockstep: the last age measured [us]

    # -- our requests ----------------------------------------------------------------------

    def request_due(self, now_s: float) -> bool:
        """A TIMESYNC request is due at our clock ``now_s`` [s] (real time only)."""
        return not self.lockstep and now_s >= self._next_request_s

    def request(self, now_s: float) -> Any:
        """The TIMESYNC request to send now (tc1 0, ts1 our clock [ns]); it is remembered
        for its answer."""
        self._next_request_s = now_s + 1.0 / REQUEST_RATE_HZ
        ts1 = round(now_s * 1e9)
        self._outstanding[ts1] = None
        while len(self._outstanding) > _OUTSTANDING:
            self._outstanding.popitem(last=False)
        self.requests += 1
        return M.MAVLink_timesync_message(0, ts1)

    # -- reads -----------------------------------------------------------------------------

    def read(self, msgs: Iterable[Any], now_s: float,
             send: Callable[[Any], None] | None = None) -> None:
        """A new read at our clock ``now_s`` [s]: take the FC's clock from its messages.
        With ``send``, a request due (:meth:`request_due`) goes out now, once the FC is heard
        (the read had a message of it), stamped as close to its sending as we can."""
        self.new_read(now_s)
        heard = False
        for msg in msgs:
            if (msg.get_srcSystem(), msg.get_srcComponent()) != self.source:
                continue
            heard = True
            mtype = msg.get_type()
            if mtype == "TIMESYNC":
                self._timesync(msg)
            elif mtype == "SYSTEM_TIME":
                ms = _int_field(msg, "time_boot_ms")
                if ms is not None:
                    self.publication(ms * 1000)
            elif mtype in ("SERVO_OUTPUT_RAW", "ACTUATOR_OUTPUT_STATUS"):
                usec = _int_field(msg, "time_usec")
                if usec is not None:
                    self.publication(self._unwrapped(usec) if mtype == "SERVO_OUTPUT_RAW"
                                     else usec)
        if send is not None and heard and self.request_due(now_s):
            send(self.request(now_s))

    def new_read(self, now_s: float) -> None:
        """Start a read at our clock ``now_s`` [s] (:meth:`read` calls it)."""
        self._read_ns = round(now_s * 1e9)
        self._read_pub = None

    def publication(self, fc_usec: int) -> None:
        """A publication-stamped FC time [us] heard in the current read. One far ahead of the
        states (another clock's, e.g. a Unix time in a TIMESYNC ts1) is not used, counted."""
        if fc_usec < 0 or (self._state_us is not None
                           and fc_usec - self._state_us > IMPLAUSIBLE_AHEAD_S * 1e6):
            self.rejected["implausible_stamp"] += 1
            return
        if self._read_pub is None or fc_usec > self._read_pub:
            self._read_pub = fc_usec
            self._last_pub = (fc_usec, self._read_ns)

    def _unwrapped(self, usec: int) -> int:
        """A uint32 ``time_usec`` (it wraps every 71.6 min) nearest to the newest FC time."""
        near = self._state_us if self._state_us is not None else 0
        return usec + round((near - usec) / _USEC_WRAP) * _USEC_WRAP

    def _timesync(self, msg: Any) -> None:
        tc1, ts1 = _int_field(msg, "tc1"), _int_field(msg, "ts1")
        if tc1 is None or ts1 is None:
            self.rejected["bad"] += 1
            return
        if tc1 == 0:  # the FC's own request: its clock when it sent it (PX4-TS-3, AP-TS-4)
            self.publication(ts1 // 1000)
            return
        if ts1 not in self._outstanding:
            self.rejected["foreign"] += 1  # not ours, a duplicate, or a stale one
            return
        del self._outstanding[ts1]
        rtt = self._read_ns - ts1
        if tc1 < 0 or rtt < 0:
            self.rejected["bad"] += 1
            return
        if rtt >= MAX_RTT_NS:  # PX4-TS-4: only samples with a low round trip
            self.rejected["rtt"] += 1
            return
        self.publication(tc1 // 1000)
        if not self.filter.update(tc1 - (ts1 + self._read_ns) / 2.0):
            self.rejected["deviation"] += 1

    # -- the FC's clock and the ages -------------------------------------------------------

    def fc_now_usec(self) -> int | None:
        """The FC's clock at the current read [us]; None when nothing tells it."""
        pub = self._read_pub
        if self.lockstep:
            return pub
        ours = self._read_ns
        if self.filter.synced:
            est: int | None = round((ours + self.filter.offset_ns) / 1000.0)
        elif self._last_pub is not None:  # no TIMESYNC: the FC runs in real time too
            fc_us, heard_ns = self._last_pub
            est = fc_us + (ours - heard_ns) // 1000
        else:
            est = None
        if pub is not None:
            est = pub if est is None else max(est, pub)
        return est

    def age_s(self, attitude_ms: int, position_lag_s: float = 0.0) -> float:
        """The age [s] of a state of the current read, stamped ``attitude_ms``, whose
        position sample is ``position_lag_s`` [s] older than its attitude's."""
        self._state_us = attitude_ms * 1000
        now = self.fc_now_usec()
        if now is not None:
            age_us: int | None = now - self._state_us
            self._held_us = age_us
        else:
            age_us = self._held_us if self.lockstep else None
        if age_us is None:
            self.clamped["unknown"] += 1
            return 0.0
        age = age_us * 1e-6
        if position_lag_s > POSITION_SPREAD_S:
            age += position_lag_s
        if not 0.0 <= age <= MAX_AGE_S:
            self.clamped["negative" if age < 0.0 else "max"] += 1
            age = min(max(age, 0.0), MAX_AGE_S)
        return age

    def aged(self, state: VehicleState | None, position_lag_s: float = 0.0
             ) -> VehicleState | None:
        """``state`` of the current read with its :meth:`age_s` (None stays None)."""
        if state is None:
            return None
        return dataclasses.replace(state, age_s=self.age_s(round(state.t * 1000),
                                                           position_lag_s))

    def stats(self) -> dict[str, Any]:
        """For the summary: requests, used samples, the offset, what was not used."""
        return {"requests": self.requests, "samples": self.filter.sequence,
                "offset_ms": self.filter.offset_ns * 1e-6 if self.filter.synced else None,
                "resets": self.filter.resets, "rejected": dict(self.rejected),
                "ages_clamped": dict(self.clamped)}
