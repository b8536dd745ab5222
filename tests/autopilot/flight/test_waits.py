"""The spin-before-block wait, when it is on, and what goes on the wire each control step."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from autopilot.flight.publish import REFERENCE_WIRE_HZ, on_the_wire
from autopilot.wire.waits import (
    DEFAULT_SPIN_S,
    MIN_SPIN_S,
    PROBE_EVERY,
    SPIN_ENV,
    SpinWait,
    force_spin,
    spin_seconds,
)


@pytest.mark.parametrize(("env", "cpus", "spin"), [
    ({}, 2, DEFAULT_SPIN_S),
    ({}, 1, 0.0),  # one core: the spinner would steal its partner's time
    ({"PYTEST_XDIST_WORKER": "gw0"}, 8, 0.0),  # the workers already fill the cores
    ({SPIN_ENV: "on"}, 1, DEFAULT_SPIN_S),
    ({SPIN_ENV: "on", "PYTEST_XDIST_WORKER": "gw1"}, 2, DEFAULT_SPIN_S),
    ({SPIN_ENV: "off"}, 16, 0.0),
    ({SPIN_ENV: " Auto "}, 2, DEFAULT_SPIN_S),
    ({SPIN_ENV: ""}, 1, 0.0),
])
def test_the_spin_is_on_only_with_cores_to_spare_unless_forced(
        env: dict[str, str], cpus: int, spin: float) -> None:
    assert spin_seconds(env, cpus) == spin


def test_a_bad_spin_setting_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="DUALDUCT_SPIN_WAIT='fast'.*auto, on, off"):
        spin_seconds({SPIN_ENV: "fast"}, 2)
    with pytest.raises(ValueError, match="expected one of"):
        force_spin("fast")


def test_the_flag_reaches_children_through_the_environment(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(SPIN_ENV, raising=False)
    force_spin(None)
    assert SPIN_ENV not in os.environ
    force_spin("off")
    assert os.environ[SPIN_ENV] == "off"
    assert spin_seconds(cpus=64) == 0.0


@pytest.fixture
def pipe() -> Iterator[tuple[int, int]]:
    r, w = os.pipe()
    yield r, w
    os.close(r)
    os.close(w)


@pytest.mark.parametrize("spin", [0.0, DEFAULT_SPIN_S])
def test_waits_return_what_is_ready_with_or_without_the_spin(pipe: tuple[int, int],
                                                             spin: float) -> None:
    r, w = pipe
    waits = SpinWait(spin)
    assert waits.wait([r], 0.0) == []
    assert waits.wait([r], 0.001) == []  # times out: nothing was written
    os.write(w, b"x")
    assert waits.wait([r], 0.0) == [r]
    assert waits.wait([r], 10.0) == [r]  # ready at once, whatever the timeout


def test_the_spin_stops_where_it_does_not_catch_the_data_and_probes_again(
        pipe: tuple[int, int]) -> None:
    r, w = pipe
    waits = SpinWait(DEFAULT_SPIN_S)
    halvings = 0
    spin = DEFAULT_SPIN_S
    while spin >= MIN_SPIN_S:
        spin /= 2.0
        halvings += 1
    for _ in range(halvings):  # nothing comes: each spin misses and halves the next
        assert waits.wait([r], 0.0001) == []
    assert waits.missed == halvings and waits.current == DEFAULT_SPIN_S
    for _ in range(PROBE_EVERY):  # no spin now: blocking waits only
        assert waits.wait([r], 0.0001) == []
    assert waits.missed == halvings
    os.write(w, b"x")
    assert waits.wait([r], 1.0) == [r]  # the probe spins in full and catches it
    assert (waits.caught, waits.current) == (1, DEFAULT_SPIN_S)


def test_a_closed_descriptor_reads_as_nothing_ready() -> None:
    r, w = os.pipe()
    os.close(r)
    os.close(w)
    assert SpinWait(DEFAULT_SPIN_S).wait([r], 0.01) == []


def test_reference_messages_go_on_the_wire_at_their_rate_of_simulation_time() -> None:
    sent_t: float | None = None
    sent = []
    for step in range(250 * 3):  # 3 s of a 250 Hz loop
        t = 0.5 + step / 250.0
        if on_the_wire(t, sent_t):
            sent.append(t)
            sent_t = t
    assert len(sent) == round(3 * REFERENCE_WIRE_HZ)
    assert sent[0] == 0.5  # the first step always
    gaps = {round(b - a, 6) for a, b in zip(sent, sent[1:], strict=False)}
    assert gaps == {round(1.0 / REFERENCE_WIRE_HZ, 6)}


def test_the_autopilot_logs_every_reference_and_sends_them_at_the_reference_wire_rate(
        flown_run: Path) -> None:
    """The SITL (the receiver) sees the reference at REFERENCE_WIRE_HZ; our own log has every
    step's."""
    from processes import read_tlog

    def counts(path: Path) -> tuple[int, int, int]:
        msgs = read_tlog(path)
        kinds = [m.get_type() for m in msgs]
        return (kinds.count("SET_ACTUATOR_CONTROL_TARGET"),
                kinds.count("POSITION_TARGET_LOCAL_NED"),
                sum(1 for m in msgs if m.get_type() == "NAMED_VALUE_FLOAT"
                    and m.name == "q_norm"))

    commands, targets, estimates = counts(flown_run / "autopilot.tlog")
    assert targets == estimates > 0.9 * commands > 1000  # every flying step
    _, sitl_targets, sitl_estimates = counts(flown_run / "sitl.tlog")
    flying_s = targets / 250.0
    assert sitl_targets == sitl_estimates
    assert abs(sitl_targets - flying_s * REFERENCE_WIRE_HZ) <= 2
