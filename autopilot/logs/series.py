"""The series model every log format is read into, and what reading can report.

:class:`FlightData` is the one shape replay and reports take, whatever the file: measured
states (:class:`StateSeries`), and where the log has them the references
(:class:`TargetSeries`), actuator commands (:class:`CommandSeries`) and the flight
controller's servo feedback (:class:`ServoFeedbackSeries`). :class:`Damage` counts
what a reader skipped; :class:`LogError` is the one error a reader raises.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.types import Reference, Vec3, VehicleState

MIN_STATES = 10  # fewer states than this cannot be replayed or reported


class LogError(ValueError):
    """A log that cannot be read or lacks what is needed (one-line message)."""


@dataclass
class Damage:
    """What was read around in a damaged log."""

    skipped_bytes: int = 0  # garbage or broken records between good records
    skipped_regions: int = 0  # places where bytes were skipped
    truncated_bytes: int = 0  # incomplete record at the end of the file
    impossible_timestamps: int = 0  # record times that cannot be true, dropped from timing
    notes: list[str] = field(default_factory=list)  # reader messages (DFReader, pyulog)

    @property
    def damaged(self) -> bool:
        """True when anything was skipped, cut off or reported by the reader."""
        return bool(self.skipped_bytes or self.truncated_bytes or self.notes
                    or self.impossible_timestamps)

    def as_dict(self) -> dict[str, Any]:
        """The counts and the first notes, for JSON output."""
        return {"damaged": self.damaged, "skipped_bytes": self.skipped_bytes,
                "skipped_regions": self.skipped_regions, "truncated_bytes": self.truncated_bytes,
                "impossible_timestamps": self.impossible_timestamps, "notes": self.notes[:5]}

    def describe(self) -> str:
        """One line for humans ('' for an intact log)."""
        parts = []
        if self.skipped_bytes:
            parts.append(f"skipped {self.skipped_bytes} bad bytes in {self.skipped_regions} "
                         f"place{'s' if self.skipped_regions != 1 else ''}")
        if self.truncated_bytes:
            parts.append(f"{self.truncated_bytes} bytes of an incomplete record at the end")
        if self.impossible_timestamps:
            parts.append(f"{self.impossible_timestamps} impossible record times dropped from "
                         "timing")
        parts += self.notes[:2]
        return "; ".join(parts)


def lacks(path: Path, what: str, counts: Counter, present: tuple[str, ...],
          damage: Damage) -> LogError:
    """The error for a log without ``what``, naming which of ``present`` it does have."""
    have = [f"{k} {counts[k]}" for k in present if counts.get(k)]
    extra = f" (it has {', '.join(have)})" if have else ""
    dmg = f"; {damage.describe()}" if damage.damaged else ""
    return LogError(f"{path}: lacks {what}{extra}{dmg}")


def vec3(a: np.ndarray) -> Vec3:
    """A row of a series as the plain 3-tuple the controller types hold."""
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass
class StateSeries:
    """Measured states in time order (NED, FRD body rates)."""

    t: np.ndarray  # s, vehicle time (time_boot_ms, TimeUS, ULog timestamp)
    position: np.ndarray  # (N, 3) m NED
    velocity: np.ndarray  # (N, 3) m/s NED
    attitude: np.ndarray  # (N, 3) rad roll, pitch, yaw
    rates: np.ndarray  # (N, 3) rad/s body p, q, r
    received: np.ndarray  # s, log record time of the message completing each state (NaN: none)
    key: np.ndarray  # int, time_boot_ms for tlogs (matches targets and commands), else -1

    def __len__(self) -> int:
        return len(self.t)

    def state(self, i: int) -> VehicleState:
        """State ``i`` as the controller takes it."""
        return VehicleState(float(self.t[i]), vec3(self.position[i]), vec3(self.velocity[i]),
                            vec3(self.attitude[i]), vec3(self.rates[i]))


@dataclass
class TargetSeries:
    """Logged references: POSITION_TARGET_LOCAL_NED joined with ATTITUDE_TARGET by time."""

    t: np.ndarray  # s
    key: np.ndarray  # time_boot_ms
    position: np.ndarray  # (N, 3) m NED
    velocity: np.ndarray  # (N, 3) m/s NED
    acceleration: np.ndarray  # (N, 3) m/s^2 NED
    attitude: np.ndarray  # (N, 3) rad
    attitude_rate: np.ndarray  # (N, 3) rad/s Euler-angle rates
    attitude_acc: np.ndarray  # (N, 3) rad/s^2, differentiated (not on the wire)

    def __len__(self) -> int:
        return len(self.t)

    def reference(self, i: int) -> Reference:
        """Target ``i`` as the controller takes its reference."""
        return Reference(vec3(self.position[i]), vec3(self.velocity[i]),
                         vec3(self.acceleration[i]), vec3(self.attitude[i]),
                         vec3(self.attitude_rate[i]), vec3(self.attitude_acc[i]))


@dataclass
class CommandSeries:
    """Logged actuator commands, the first one answering each state."""

    key: np.ndarray  # time_boot_ms of the state answered
    wire: np.ndarray  # (N, 6) values as on the wire (controls, DO_SET_ACTUATOR -1..1, or PWM)
    controls: np.ndarray  # (N, 6) normalised [T1, T2, alpha1, alpha2, beta1, beta2]
    sent: np.ndarray  # s, log record time
    profile: str  # output profile of the messages (autopilot.wire.output_profiles.PROFILES)

    def __len__(self) -> int:
        return len(self.key)


@dataclass
class ServoFeedbackSeries:
    """What the flight controller applied and what the actuators achieved, sampled together
    (the SITL's ACTUATOR_OUTPUT_STATUS, :data:`autopilot.wire.protocol.SERVO_FEEDBACK_ACTIVE`)."""

    t: np.ndarray  # s, vehicle time of each sample (time_usec)
    applied: np.ndarray  # (N, 6) normalised [T1, T2, alpha1, alpha2, beta1, beta2] being applied
    actual: np.ndarray  # (N, 6) actual actuator states [N, N, rad, rad, rad, rad]

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class FlightData:
    """Everything replay and reports use from one log."""

    path: Path
    kind: str  # "tlog", "dataflash", "ulog"
    states: StateSeries
    paired: bool  # states are exact ATTITUDE + LOCAL_POSITION_NED pairs (as we fly on them)
    targets: TargetSeries | None
    commands: CommandSeries | None
    named: dict[str, tuple[np.ndarray, np.ndarray]]  # NAMED_VALUE_FLOAT: key ms, value
    step_keys: np.ndarray | None  # time_boot_ms of our autopilot's control steps (q_norm)
    records: list[tuple[int, bytes]]  # tlog: (timestamp us, raw packet) in file order
    counts: dict[str, int]  # messages by type
    damage: Damage
    sources: dict[str, str] = field(default_factory=dict)  # state part -> message read for it
    servo_feedback: ServoFeedbackSeries | None = None  # None: the log has no servo feedback

    @property
    def duration(self) -> float:
        """Span of the state stream [s]."""
        return float(self.states.t[-1] - self.states.t[0]) if len(self.states) else 0.0

    def summary(self) -> dict[str, Any]:
        """Plain facts about the log for JSON output."""
        return {"path": str(self.path), "format": self.kind, "states": len(self.states),
                "paired_states": self.paired, "duration_s": self.duration,
                "targets": len(self.targets) if self.targets is not None else 0,
                "commands": len(self.commands) if self.commands is not None else 0,
                "command_profile": self.commands.profile if self.commands is not None else None,
                "servo_feedback": len(self.servo_feedback) if self.servo_feedback is not None
                else 0,
                "records": len(self.records) or sum(self.counts.values()),
                "sources": self.sources, "damage": self.damage.as_dict()}
