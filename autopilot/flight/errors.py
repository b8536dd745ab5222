"""Why a flight could not start or was aborted: the errors of the phase machine."""

from __future__ import annotations

__all__ = ["FirmwareRefused", "FlightError", "SetupRefused", "StartRefused"]


class FlightError(RuntimeError):
    """The flight could not start or was aborted (no link, arming refused, ...)."""


class StartRefused(FlightError):
    """The vehicle stands beyond the tolerance of a mission pinned to absolute coordinates."""


class FirmwareRefused(FlightError):
    """The flight controller runs a firmware release the output profile cannot fly."""


class SetupRefused(FlightError):
    """The flight controller's parameters would keep the output profile from flying (a PX4
    that would take the RC-loss failsafe instead of OFFBOARD)."""
