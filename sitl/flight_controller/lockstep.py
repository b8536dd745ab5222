"""The lockstep handshake over MAVLink: when the simulation clock may advance, re-sends, and
real-time pacing.

In lockstep the plant advances one control period P per answer of the companion, so a run is
deterministic whatever the machine's load. The counting (the frame a command answers, the
periods it runs) is :class:`sitl.clock.Frames`'s, shared with the in-process engine; this
module adds what the wall clock decides. The rules, as the companion sees them:

1. P is the interval of the state stream the companion answers (ATTITUDE, LOCAL_POSITION_NED
   while ATTITUDE is off; :meth:`sitl.flight_controller.streams.Peer.control_period`, 20 ms
   with both off: :func:`sitl.clock.period_steps`), in whole physics steps.
2. After publishing the state of simulation time t, the SITL processes what arrives in order.
   The first actuator command from the companion that answers this state (any of the four
   kinds, addressed to us, valid or not, armed or not) is the clock tick: the command is
   applied (when obeyed) and the plant advances exactly P; then the state of t + P is
   published. A command answers the state when its ``time_usec`` is the state's stamp
   (its ATTITUDE's ``time_boot_ms``: the sample's time where the firmware stamps so,
   docs/firmware/px4.md PX4-ST-1; SET_ACTUATOR_CONTROL_TARGET, HIL_ACTUATOR_CONTROLS; 0 means
   unstamped) or, unstamped
   (RC_CHANNELS_OVERRIDE, DO_SET_ACTUATOR), when it is the first since the publication that
   came in a later read of the companion link than the one being handled when the state went
   out (what that read brought was waiting before the companion could see the state: a
   duplicate, or a command the companion sent while the SITL was slow to publish).
   Duplicates and answers to older states are counted as ``stale`` and ignored, so a
   duplicated or reordered datagram cannot shift the clock (for stamped commands: an
   unstamped duplicate that arrives in a later read after the tick answers the next state,
   which is why the companion answers a re-send once and never one read with a new state).
   Other messages
   (arm, mode, interval requests, the companion's own telemetry) are handled where they fall
   between ticks.
3. The companion answers each new state (a ``time_boot_ms`` it has not answered) with exactly
   one actuator command, and answers a repeated state by re-sending that command. A slot
   whose sample was published already sends no state (PX4-ST-3: while the sensors' latency
   fills at boot, or after an interval change): the plant runs on to the next slot, one
   answer can cover several periods.
4. Lost packets: with no tick for ``resend_s`` of wall time after the state went out (the
   companion's time to answer, not the SITL's own to publish) it is published again (same
   stamp), so a lost state or a lost answer costs one re-send, not a stall. Before the first
   tick the state of t = 0 and a HEARTBEAT are re-sent every :data:`BOOT_RESEND_S`.
5. When no tick arrives for ``timeout_s`` of wall time after the first one (counted from the
   publication of the state waiting for it, as the re-sends are), the SITL paces physics in
   real time (so the offboard-loss failsafe fires) and obeys commands as they arrive, until
   an answer to a published state ticks the clock again.

:class:`Lockstep` holds this state and these rules and nothing else: it never touches a socket
and takes the wall time as an argument, so the handshake is testable on its own. With
``enabled=False`` (the real-time SITL) it only paces physics by the wall clock.
"""

from __future__ import annotations

import enum

from sitl.clock import Frames, SimClock

BOOT_RESEND_S = 0.1  # s wall, re-send period of the t = 0 state and HEARTBEAT before the first tick
MAX_PACING_WAIT_S = 0.05  # s wall, longest wait for the next physics event in real time


class Answer(enum.Enum):
    """How a companion actuator command counts for the clock."""

    NONE = "none"  # no clock answer: real time, or between states in the fallback
    STALE = "stale"  # a duplicate or the answer to an older state: ignore the command
    TICK = "tick"  # the answer to the published state: advance one control period


class Due(enum.Enum):
    """What the handshake asks for after the received messages were handled."""

    NOTHING = "nothing"
    BOOT_RESEND = "boot-resend"  # before the first tick: the state and a HEARTBEAT again
    RESEND = "resend"  # the state again (it or its answer was lost)
    FALLBACK = "fallback"  # the companion went silent: real-time pacing from now on


class Lockstep:
    """The lockstep clock handshake with its real-time fallback.

    Parameters
    ----------
    clock : SimClock
        Simulation time; its physics rate paces real time, its :class:`~sitl.clock.Frames`
        (:attr:`frames`) count the lockstep.
    resend_s : float
        Wall time without a tick before the published state is re-sent [s].
    timeout_s : float
        Wall time without a tick, after the first, before real-time pacing [s].
    enabled : bool
        False: no handshake, physics always follows the wall clock.
    """

    def __init__(self, clock: SimClock, resend_s: float, timeout_s: float,
                 enabled: bool = True) -> None:
        self.rate_hz = clock.rate_hz
        self.frames = Frames(clock)
        self.resend_s = resend_s
        self.timeout_s = timeout_s
        self.enabled = enabled
        self.started = False  # the first tick was seen
        self.fallback = False  # pacing in real time while the companion is silent
        self.stale = 0  # duplicate answers and answers to older states, ignored
        self.resends = 0  # states re-sent because no answer came
        self._last_tick_wall = 0.0  # s wall, the last tick or the publication after it
        self._last_resend_wall = 0.0  # s wall, the start or the last re-send
        self._pacing_base = (0.0, 0)  # (s wall, step) at which real-time pacing started
        self.paced = False  # the pacing base is set (start, or a fallback)

    @property
    def ticks(self) -> int:
        """Answers that advanced the clock."""
        return self.frames.ticks

    @property
    def answered(self) -> bool:
        """True when the last published state has had its tick."""
        return self.frames.answered

    @property
    def realtime(self) -> bool:
        """True while physics follows the wall clock (no handshake, or the fallback)."""
        return not self.enabled or self.fallback

    def start(self, now: float, step: int) -> None:
        """The first state went out at wall time ``now`` [s], simulation step ``step``."""
        self._last_resend_wall = now
        self._pacing_base = (now, step)
        self.paced = True

    def published(self, state_usec: int, read: int, now: float) -> None:
        """A new companion state of time ``state_usec`` [us] went out at wall time ``now`` [s],
        while the companion link's read number ``read``
        (:attr:`~autopilot.wire.endpoint.MavLink.reads`) was being handled: it waits for its
        answer, and the companion's time to give it starts now (a stall of the SITL between
        the tick and this publication is not the companion's)."""
        self.frames.published(state_usec, read)
        self._last_tick_wall = max(self._last_tick_wall, now)

    def answer(self, stamp: int, read: int) -> Answer:
        """Judge a companion actuator command; stale ones are counted.

        Parameters
        ----------
        stamp : int
            The command's ``time_usec`` [us]; 0 for an unstamped command.
        read : int
            The number of the companion link's read that brought it.
        """
        if not self.enabled:
            return Answer.NONE
        if self.frames.answers(stamp, read):
            return Answer.TICK  # (in the fallback: the companion is back)
        if self.fallback:
            return Answer.NONE
        self.stale += 1
        return Answer.STALE

    def tick(self, now: float) -> bool:
        """Record the tick of an :data:`Answer.TICK` at wall time ``now`` [s].

        Returns
        -------
        bool
            True when the tick ends a real-time fallback.
        """
        self.frames.tick()
        self._last_tick_wall = now
        self.started = True
        resumed = self.fallback
        self.fallback = False
        return resumed

    def resend_wait(self, now: float) -> float:
        """Wall time [s] the SITL may wait for messages before :meth:`poll` is due."""
        if not self.started:
            return max(0.0, BOOT_RESEND_S - (now - self._last_resend_wall))
        since = now - max(self._last_tick_wall, self._last_resend_wall)
        return max(0.0, self.resend_s - since)

    def poll(self, now: float, step: int) -> Due:
        """What is due at wall time ``now`` [s], simulation step ``step``; records it as done."""
        if self.realtime:
            return Due.NOTHING
        if not self.started:
            if now - self._last_resend_wall >= BOOT_RESEND_S:
                self._last_resend_wall = now
                return Due.BOOT_RESEND
            return Due.NOTHING
        if now - self._last_tick_wall > self.timeout_s:
            self.fallback = True
            self.frames.release()  # only a state published from now on resumes the clock
            self._pacing_base = (now, step)
            self.paced = True
            return Due.FALLBACK
        if not self.answered and \
                now - max(self._last_tick_wall, self._last_resend_wall) >= self.resend_s:
            self.resends += 1
            self._last_resend_wall = now
            return Due.RESEND
        return Due.NOTHING

    def pacing_wait(self, now: float, step: int) -> float:
        """Real time: wall time [s] to wait until simulation step ``step`` is due."""
        base_wall, base_step = self._pacing_base
        due = base_wall + (step - base_step) / self.rate_hz
        return min(MAX_PACING_WAIT_S, max(0.0, due - now))

    def pacing_usec(self, now: float) -> int:
        """Real time: the simulation time [us] that wall time ``now`` [s] has reached."""
        base_wall, base_step = self._pacing_base
        return round(base_step * 1e6 / self.rate_hz + (now - base_wall) * 1e6)

    def boot_time_ns(self, step_usec: int, now: float) -> int:
        """The flight controller's boot clock [ns] at wall time ``now`` [s]: ``step_usec``,
        the simulation time of its physics step; in real time the clock runs between physics
        events too (``hrt_absolute_time()``, ``micros64()``)."""
        if self.realtime and self.paced:
            step_usec = max(step_usec, self.pacing_usec(now))
        return step_usec * 1000

    def pacing_step(self, now: float) -> int:
        """Real time: the simulation step that wall time ``now`` [s] has reached."""
        base_wall, base_step = self._pacing_base
        return base_step + int((now - base_wall) * self.rate_hz)
