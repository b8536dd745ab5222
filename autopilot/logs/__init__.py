"""Flight logs read into plain time series, whatever wrote them.

:func:`read_log` tells the format from the file's first bytes and returns one
:class:`FlightData`: states, and where the log has them references, actuator commands and
NAMED_VALUE_FLOAT series. Replay (:mod:`autopilot.analysis.replay`) and reports take only that.

Modules, one per format around one series model:

* :mod:`~autopilot.logs.series`: :class:`FlightData` and its series (states, targets,
  commands, servo feedback where a log has it: only our SITL's tlogs), :class:`Damage`,
  :class:`LogError`, :data:`MIN_STATES`.
* :mod:`~autopilot.logs.formats`: format sniffing (:func:`log_format`), :func:`read_log` and
  :func:`read_packets` (a tlog's raw packets, for re-publishing).
* :mod:`~autopilot.logs.tlog_records`: a MAVLink ``.tlog``'s records read around damage
  (:func:`scan_tlog`).
* :mod:`~autopilot.logs.tlog`: tlogs (ours, MAVProxy's, QGroundControl's): ATTITUDE +
  LOCAL_POSITION_NED states, POSITION_TARGET_LOCAL_NED + ATTITUDE_TARGET references, commands
  of every output profile (:mod:`autopilot.wire.output_profiles`).
* :mod:`~autopilot.logs.dataflash`: ArduPilot DataFlash ``.bin`` of every generation, TimeUS
  or TimeMS (pymavlink ``DFReader``; the messages read per era are in its docstring).
* :mod:`~autopilot.logs.ulog`: PX4 ULog ``.ulg`` (``pyulog``).
* :mod:`~autopilot.logs.resample`: attitude and position streams put on one time base.

Damage is read around, never fatal: a tlog cut inside a packet keeps every whole record before
the cut; garbage spliced into a tlog is skipped up to the next record that decodes and counted
in :class:`Damage`, as are DFReader's skips, DataFlash messages whose fields do not read and
FMT definitions DFReader refuses, and pyulog's corruption flag. A log that lacks what replay
and reports need raises :class:`LogError` naming what is missing (and what it has). Which
messages the states came from is ``FlightData.sources``.

To add a format: a module with ``read_<format>(path) -> FlightData`` that raises
:class:`LogError` and fills :class:`Damage`, its first bytes in
:func:`~autopilot.logs.formats.detect_format`, and its branch in :func:`read_log`.
"""

from autopilot.logs.formats import log_format, read_log, read_packets
from autopilot.logs.series import (
    MIN_STATES,
    CommandSeries,
    Damage,
    FlightData,
    LogError,
    ServoFeedbackSeries,
    StateSeries,
    TargetSeries,
)
from autopilot.logs.tlog_records import scan_tlog

__all__ = [
    "MIN_STATES",
    "CommandSeries",
    "Damage",
    "FlightData",
    "LogError",
    "ServoFeedbackSeries",
    "StateSeries",
    "TargetSeries",
    "log_format",
    "read_log",
    "read_packets",
    "scan_tlog",
]
