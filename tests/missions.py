"""Hypothesis strategies of mission mappings, valid and invalid within the size caps, shared
by the in-process and the flying property tests of bad input."""

from __future__ import annotations

from hypothesis import strategies as st

NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                    st.integers(-10**6, 10**6), st.sampled_from([0, -1, 1e308, 1e-191, 89.9, 90]))
BAD = st.one_of(NUMBER, st.text(max_size=5), st.none(), st.booleans(),
                 st.lists(NUMBER, max_size=4))


def mostly(good: st.SearchStrategy) -> st.SearchStrategy:
    """``good`` nine times in ten, else any bad value."""
    return st.integers(0, 9).flatmap(lambda n: BAD if n == 0 else good)


ANGLES = mostly(st.lists(st.floats(-85, 85), min_size=3, max_size=3))
POSITION = mostly(st.lists(st.floats(-5, 0), min_size=3, max_size=3))
SECONDS = mostly(st.floats(0.5, 10.0))


def segment() -> st.SearchStrategy:
    return mostly(st.one_of(
        st.fixed_dictionaries({"takeoff": st.fixed_dictionaries(
            {"altitude_m": mostly(st.floats(0.5, 5)), "duration_s": SECONDS})}),
        st.fixed_dictionaries({"hold": st.fixed_dictionaries(
            {"duration_s": SECONDS},
            optional={"attitude_deg": ANGLES, "position_m": POSITION,
                      "transition_s": SECONDS})}),
        st.fixed_dictionaries({"land": st.fixed_dictionaries(
            {"duration_s": SECONDS}, optional={"level_s": SECONDS})}),
        st.fixed_dictionaries({"helix": st.fixed_dictionaries(
            {"radius_m": mostly(st.floats(0.5, 3)), "rate_rad_s": mostly(st.floats(0.1, 1)),
             "duration_s": SECONDS}, optional={"attitude_deg": ANGLES})}),
    ))


MISSIONS = st.fixed_dictionaries(
    {"segments": mostly(st.lists(segment(), min_size=1, max_size=4))},
    optional={
        "name": st.text(min_size=1, max_size=8),
        "initial": st.fixed_dictionaries({}, optional={"attitude_deg": ANGLES}),
        "controller": st.fixed_dictionaries({}, optional={
            "L1": mostly(st.floats(0.1, 400)), "rate_hz": mostly(st.floats(50, 1000))}),
        "abort": st.fixed_dictionaries({}, optional={
            "attitude_error_deg": mostly(st.floats(1, 90)),
            "action": st.sampled_from(["land", "hold-trim", "disarm", "pray"])}),
        "sim": st.just({}),
    })
