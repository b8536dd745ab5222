"""What every test module shares: the three markers, the hypothesis profile and the flown run
folder.

Markers: a test that opens a socket or starts a process is marked ``process`` (per module with
``pytestmark``, or per test); an in-process test that takes seconds (a whole mission flown or
integrated, a long property run) is marked ``slow``; every other test is a ``unit`` test.
In-process tests are kept honest: inside a ``unit`` or ``slow`` test, creating a socket or a
child process fails the test. ``python -m pytest -m unit`` runs the fast inner loop alone;
the full suite runs all three.
"""

from __future__ import annotations

import socket
import subprocess
from pathlib import Path
from typing import Any

import property_budget
import pytest
from hypothesis import settings
from processes import fly_short

# Every property test: no per-example deadline (hypothesis' default 200 ms fails a test, or
# calls it flaky, when a loaded machine descheduled one example; bounds belong in the test)
# and derandomized, so CI on a fresh machine runs the examples every other run did.
settings.register_profile("dualduct", deadline=None, derandomize=True)
settings.load_profile("dualduct")


def pytest_configure(config: pytest.Config) -> None:
    property_budget.UNIT_LOOP = config.getoption("markexpr") == "unit"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if "flown_run" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.process)  # it reads a flight flown in SITL processes
        if item.get_closest_marker("process") is None and item.get_closest_marker("slow") is None:
            item.add_marker(pytest.mark.unit)


def _forbidden(what: str) -> Any:
    def refuse(*_args: Any, **_kwargs: Any) -> Any:
        raise AssertionError(f"a unit test must not create {what}: mark it pytest.mark.process")
    return refuse


@pytest.fixture(autouse=True)
def _unit_tests_stay_in_process(request: pytest.FixtureRequest,
                                monkeypatch: pytest.MonkeyPatch) -> None:
    if request.node.get_closest_marker("process") is None:
        monkeypatch.setattr(socket, "socket", _forbidden("a socket"))
        monkeypatch.setattr(subprocess, "Popen", _forbidden("a child process"))


@pytest.fixture(scope="session")
def flown_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One ``dualduct sim`` run folder of the short mission, shared by the log, replay and
    report tests of this worker (read it, do not write into it)."""
    return fly_short(tmp_path_factory.mktemp("flown"))
