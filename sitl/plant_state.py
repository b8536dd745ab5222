"""The plant's truth state, the one record that the plant, its tests and its users share.

:class:`PlantState` is a copy of everything the plant integrates: the rigid body (NED position
and velocity, the FRD -> NED attitude quaternion, FRD body rates) and the six actuators with
their rates. :func:`rotation_matrix` reads its attitude as a matrix. Nothing here computes
dynamics; the modules that do (:mod:`sitl.dynamics`, :mod:`sitl.actuator_dynamics`,
:mod:`sitl.wrench`) and the sensor model can import it without importing the plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from autopilot.frames import quaternion_to_euler
from autopilot.types import Vec3


def _zeros3() -> np.ndarray:
    return np.zeros(3)


def _zeros2() -> np.ndarray:
    return np.zeros(2)


def _identity_quaternion() -> np.ndarray:
    return np.array([1.0, 0.0, 0.0, 0.0])


@dataclass
class PlantState:
    """Truth state of the plant (NED / FRD, SI units); per-duct pairs are (right, left)."""

    t: float = 0.0  # s
    position: np.ndarray = field(default_factory=_zeros3)  # m, NED
    velocity: np.ndarray = field(default_factory=_zeros3)  # m/s, NED
    quaternion: np.ndarray = field(default_factory=_identity_quaternion)  # (w, x, y, z), FRD -> NED
    rates: np.ndarray = field(default_factory=_zeros3)  # rad/s, body FRD (p, q, r)
    thrust: np.ndarray = field(default_factory=_zeros2)  # N, per duct
    alpha: np.ndarray = field(default_factory=_zeros2)  # rad, longitudinal tilts
    beta: np.ndarray = field(default_factory=_zeros2)  # rad, lateral tilts
    fan_speed: np.ndarray = field(default_factory=_zeros2)  # rad/s, sqrt(T / k_t)
    on_ground: bool = False  # resting on (or touching) the ground
    thrust_rate: np.ndarray = field(default_factory=_zeros2)  # N/s, over the last step
    alpha_rate: np.ndarray = field(default_factory=_zeros2)  # rad/s
    beta_rate: np.ndarray = field(default_factory=_zeros2)  # rad/s

    @property
    def attitude(self) -> Vec3:
        """ZYX Euler angles (roll, pitch, yaw) [rad] of the quaternion."""
        q = self.quaternion
        return quaternion_to_euler((float(q[0]), float(q[1]), float(q[2]), float(q[3])))


def rotation_matrix(q: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """Rotation matrix FRD -> NED of a unit quaternion.

    Parameters
    ----------
    q : array_like, shape (4,)
        Quaternion (w, x, y, z) rotating body FRD to NED.

    Returns
    -------
    ndarray, shape (3, 3)
        R with v_ned = R v_frd.
    """
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
