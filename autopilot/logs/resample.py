"""Attitude and position streams put on one time base, for logs that do not pair them.

Our autopilot flies on exact ATTITUDE + LOCAL_POSITION_NED pairs; foreign tlogs, DataFlash and
ULog logs sample attitude and position at their own rates. Those are resampled here onto the
attitude times (position and velocity linearly interpolated, never extrapolated), after
dropping samples out of time order (:func:`increasing`) and non-finite samples.
"""

from __future__ import annotations

import bisect

import numpy as np

from autopilot.frames import euler_rates_to_body_rates
from autopilot.logs.series import StateSeries, vec3


def rows(values: list, width: int = 3) -> np.ndarray:
    """Records of ``width`` numbers as an (N, width) float array (also when empty)."""
    return np.asarray(values, dtype=float).reshape(-1, width)


def increasing(t: np.ndarray) -> np.ndarray:
    """Mask keeping the longest run of samples in strictly increasing time order.

    Duplicates and non-finite times are dropped; a lone impossible time (a flipped bit in a
    timestamp) drops only itself, not everything after it; after a time reset the longer
    part of the log is kept. O(n log n) (patience sorting).
    """
    n = len(t)
    keep = np.zeros(n, dtype=bool)
    finite = np.flatnonzero(np.isfinite(t))
    if not len(finite):
        return keep
    tails: list[float] = []  # smallest last time of a run of each length
    tail_at: list[int] = []  # index of that last sample
    before = np.full(n, -1, dtype=np.int64)  # previous sample of the run ending at i
    for i in finite.tolist():
        v = float(t[i])
        k = bisect.bisect_left(tails, v)
        if k < len(tails) and tails[k] == v:
            continue  # a duplicate time: the first sample stays
        if k:
            before[i] = tail_at[k - 1]
        if k == len(tails):
            tails.append(v)
            tail_at.append(i)
        else:
            tails[k], tail_at[k] = v, i
    j = tail_at[-1]
    while j >= 0:
        keep[j] = True
        j = int(before[j])
    return keep


def interpolated_states(t_att: np.ndarray, attitude: np.ndarray, rates: np.ndarray | None,
                        t_pos: np.ndarray, position: np.ndarray,
                        velocity: np.ndarray) -> StateSeries:
    """States at the attitude times inside the position span, position interpolated.

    Parameters
    ----------
    t_att : ndarray
        Attitude sample times [s], increasing.
    attitude : ndarray
        (N, 3) roll, pitch, yaw [rad].
    rates : ndarray or None
        (N, 3) body rates [rad/s] at the attitude times; None to differentiate the attitude.
    t_pos : ndarray
        Position sample times [s], increasing.
    position, velocity : ndarray
        (M, 3) NED [m] and [m/s].

    Returns
    -------
    StateSeries
        Without receive times (NaN) or keys (-1).
    """
    ok = np.isfinite(attitude).all(axis=1) & np.isfinite(t_att)
    if rates is not None:
        ok &= np.isfinite(rates).all(axis=1)
        rates = rates[ok]
    t_att, attitude = t_att[ok], attitude[ok]
    good = np.isfinite(position).all(axis=1) & np.isfinite(velocity).all(axis=1)
    t_pos, position, velocity = t_pos[good], position[good], velocity[good]
    sel = (t_att >= t_pos[0]) & (t_att <= t_pos[-1]) if len(t_pos) else np.zeros(0, bool)
    t = t_att[sel]
    att = attitude[sel]
    if rates is None:
        rates = body_rates_from_euler(t, att)
    else:
        rates = rates[sel]

    def interp(v: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, t_pos, v[:, i]) for i in range(3)])

    n = len(t)
    return StateSeries(t, interp(position), interp(velocity), att, rates,
                       np.full(n, np.nan), np.full(n, -1, dtype=np.int64))


def body_rates_from_euler(t: np.ndarray, att: np.ndarray) -> np.ndarray:
    """Body rates [rad/s] from differentiated Euler angles (logs without rate data)."""
    if len(t) < 2:
        return np.zeros((len(t), 3))
    unwrapped = np.unwrap(att, axis=0)
    d = np.gradient(unwrapped, t, axis=0)
    return rows([euler_rates_to_body_rates(vec3(a), vec3(r)) for a, r in zip(att, d,
                                                                           strict=True)])
