"""The flight-controller personalities of ``dualduct sitl --firmware NAME``.

Each is a :class:`~sitl.firmware.core.FlightController` subclass in a module a reader can hold
against the firmware it imitates:

* ``ideal``: the permissive core, for thesis-style experiments (no firmware's rules);
* ``px4-1.13``, ``px4-1.14``: :mod:`sitl.firmware.px4`;
* ``ardupilot-copter``: :mod:`sitl.firmware.ardupilot`.

``dualduct sim`` flies against the personality its output profile targets
(``OutputProfile.firmware`` in :mod:`autopilot.link.outputs`) unless told otherwise. Imports are
lazy: choosing one personality loads only its module.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sitl.firmware.core import FlightController

FIRMWARES = {
    "ideal": "sitl.firmware.core:FlightController",
    "px4-1.13": "sitl.firmware.px4:Px4v113",
    "px4-1.14": "sitl.firmware.px4:Px4v114",
    "ardupilot-copter": "sitl.firmware.ardupilot:ArduCopter",
}
DEFAULT_FIRMWARE = "px4-1.13"  # dualduct sitl without --firmware: what `dualduct fly` targets


def firmware_class(name: str) -> type[FlightController]:
    """The flight-controller class of personality ``name`` (a key of :data:`FIRMWARES`)."""
    try:
        module, cls = FIRMWARES[name].split(":")
    except KeyError:
        raise ValueError(f"unknown firmware {name!r}; choose one of {', '.join(FIRMWARES)}"
                         ) from None
    return getattr(importlib.import_module(module), cls)
