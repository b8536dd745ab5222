"""The optional JIT of the plant's integrator: the same source functions, compiled by numba.

:func:`sitl.dynamics.rk4_step` and the :func:`sitl.dynamics.rigid_body_derivative` it calls
four times are float arithmetic on tuples, which numba compiles as they are: :func:`integrator`
hands the plant either those pure-Python functions or numba's compilation of the very same code
objects (no second copy of the physics). The compiled step gives the same numbers (no fast-math:
IEEE operations in the source's order; ``tests/sitl/test_dynamics.py`` holds them to 1e-12).

Pure Python is the default. ``DUALDUCT_JIT=on`` (inherited by the SITL child of ``dualduct
sim``) selects the compiled step when numba is installed (``pip install -e '.[fast]'``); without
numba it warns once and stays in Python. Compiled code is cached beside the sources, so only the
first run pays the compilation (a few seconds).
"""

from __future__ import annotations

import functools
import types
import warnings
from collections.abc import Callable, Mapping
from typing import Any

from autopilot.config import env_choice
from sitl import dynamics

JIT_ENV = "DUALDUCT_JIT"
"""Environment variable: ``on`` compiles the plant's integrator with numba, ``off`` (default)
keeps it in Python."""
JIT_CHOICES = ("off", "on")


def jit_requested(env: Mapping[str, str] | None = None) -> bool:
    """True when :data:`JIT_ENV` asks for the compiled integrator.

    Raises
    ------
    ValueError
        :data:`JIT_ENV` holds something other than :data:`JIT_CHOICES`.
    """
    return env_choice(JIT_ENV, JIT_CHOICES, env) == "on"


@functools.cache
def compiled_rk4_step() -> Callable[..., tuple[float, ...]] | None:
    """numba's compilation of :func:`sitl.dynamics.rk4_step`; None when numba is absent."""
    try:
        import numba
    except ImportError:
        return None
    derivative = numba.njit(cache=True)(dynamics.rigid_body_derivative)
    # rk4_step's own code, with its global rigid_body_derivative bound to the compiled one
    scope: dict[str, Any] = {**vars(dynamics), "rigid_body_derivative": derivative}
    step = types.FunctionType(dynamics.rk4_step.__code__, scope, "rk4_step")
    step.__module__ = dynamics.__name__
    step.__qualname__ = dynamics.rk4_step.__qualname__
    return numba.njit(cache=True)(step)


def integrator(env: Mapping[str, str] | None = None) -> Callable[..., tuple[float, ...]]:
    """The RK4 step the plant uses: compiled when requested and available, else Python."""
    if not jit_requested(env):
        return dynamics.rk4_step
    step = compiled_rk4_step()
    if step is None:
        warnings.warn(f"{JIT_ENV}=on but numba is not installed (pip install -e '.[fast]'): "
                      "the plant stays in pure Python", RuntimeWarning, stacklevel=2)
        return dynamics.rk4_step
    return step
