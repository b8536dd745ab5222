"""The flight-controller personalities of ``dualduct sitl --firmware NAME``.

Each is a :class:`~sitl.flight_controller.core.FlightController` subclass in a module a reader can
hold against the firmware it imitates:

* ``ideal``: the permissive core, for thesis-style experiments (no firmware's rules);
* ``px4-1.13``, ``px4-1.14``: :mod:`sitl.flight_controller.px4`;
* ``ardupilot-copter``: :mod:`sitl.flight_controller.ardupilot`.

``dualduct sim`` flies against the personality its output profile targets
(``OutputProfile.firmware`` in :mod:`autopilot.wire.output_profiles`) unless told otherwise. Imports
are lazy: choosing one personality loads only its module.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from autopilot.wire.output_profiles import DEFAULT_PROFILE, PROFILE_CLASSES

if TYPE_CHECKING:
    from sitl.flight_controller.core import FlightController

FIRMWARES = {
    "ideal": "sitl.flight_controller.core:FlightController",
    "px4-1.13": "sitl.flight_controller.px4:Px4v113",
    "px4-1.14": "sitl.flight_controller.px4:Px4v114",
    "ardupilot-copter": "sitl.flight_controller.ardupilot:ArduCopter",
}
# dualduct sitl without --firmware: the personality the default output profile targets
DEFAULT_FIRMWARE = PROFILE_CLASSES[DEFAULT_PROFILE].firmware


def firmware_class(name: str) -> type[FlightController]:
    """The flight-controller class of personality ``name`` (a key of :data:`FIRMWARES`)."""
    try:
        module, cls = FIRMWARES[name].split(":")
    except KeyError:
        raise ValueError(f"unknown firmware {name!r}; choose one of {', '.join(FIRMWARES)}"
                         ) from None
    return getattr(importlib.import_module(module), cls)
