"""The thesis's results reproduced on the control model: the nominal, robust and adaptive laws
on the pitched hovers and the helix, and the cases that diverge at the Euler singularity."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from autopilot.analysis.reproduce import (
    Case,
    Divergence,
    divergence_text,
    rk4_step,
    simulate,
    write_plots,
)
from autopilot.cli import main
from autopilot.control.model import ControlModel
from autopilot.vehicle.airframe import load_airframe


@pytest.fixture(scope="module")
def hover30():
    return {(law, dist): simulate(Case("hover30", law, dist)).metrics
            for law in ("nominal", "robust", "adaptive") for dist in (False, True)}


@pytest.mark.slow
def test_nominal_converges_without_disturbance(hover30):
    assert hover30[("nominal", False)]["max_err_last_5s"] < 1e-6


@pytest.mark.slow
def test_adaptive_rejects_the_thesis_disturbance(hover30):
    nominal, adaptive = hover30[("nominal", True)], hover30[("adaptive", True)]
    assert adaptive["max_err_last_5s"] * 10 < nominal["max_err_last_5s"]
    assert adaptive["max_err_last_5s"] < adaptive["max_err_5_10s"]  # keeps shrinking
    assert adaptive["max_err_last_5s"] < 1e-2 * adaptive["max_err_first_5s"]


@pytest.mark.slow
def test_robust_stays_inside_its_ultimate_bound():
    run = simulate(Case("hover45", "robust", True))
    settled = run.t > 5.0
    assert run.q_norm[settled].max() <= 1.0  # the bound r it was designed for
    assert run.q_norm[:100].max() > 1.0  # and it did start outside


@pytest.mark.slow
def test_adaptive_tracks_the_helix():
    m = simulate(Case("helix", "adaptive", True)).metrics
    assert m["max_pos_err_last_5s"] < 1e-2
    assert m["max_err_last_5s"] < m["max_err_5_10s"]


@pytest.mark.process
def test_cli_json_runs_a_subset(tmp_path):
    r = subprocess.run([sys.executable, "-m", "autopilot", "reproduce", "--missions", "hover60",
                        "--laws", "nominal", "--duration", "10", "--json", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert [(x["law"], x["disturbed"]) for x in rows] == [("nominal", False), ("nominal", True)]
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert "hover60_nominal_clean_attitude.png" in pngs and len(pngs) == 6
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in tmp_path.glob("*.png"))


@pytest.mark.unit
def test_rk4_stops_inside_a_step_at_the_euler_singularity():
    seen = []

    def deriv(t, q, v, u):
        seen.append(list(q))
        return [0.0] * 6

    # theta' = 10 rad/s carries theta 3e-3 rad past pi/2 by the first half step
    q, v = [0.0, math.pi / 2 - 2e-3, 0.0, 0.0, 0.0, 0.0], [0.0, 10.0, 0.0, 0.0, 0.0, 0.0]
    with pytest.raises(Divergence) as caught:
        rk4_step(deriv, 1.0, q, v, [0.0] * 6, 1e-3)
    assert caught.value.t == pytest.approx(1.0005)
    assert caught.value.reason.startswith("Euler singularity")
    assert seen == [q]  # the model never saw the singular substep


@pytest.mark.unit
def test_rk4_reports_a_non_finite_substep_before_the_model_sees_it():
    model = ControlModel(load_airframe("thesis_table"))

    def deriv(t, q, v, u):
        return model.accelerations(q, v, u)

    # an input this large overflows the first stage; sin(inf) in the next raised ValueError
    with pytest.raises(Divergence, match=r"diverged at t = 0\.001 s \(non-finite state\)"):
        rk4_step(deriv, 0.0005, [0.0] * 6, [0.0] * 6, [1e308] * 6, 1e-3)


@pytest.mark.unit
def test_a_singular_start_is_a_diverged_row():
    run = simulate(Case("hover30", "nominal", False, 10.0),
                   q0=[0.0, math.pi / 2 - 1e-4, 0.0, 0.0, 0.0, 0.0])
    m = run.metrics
    assert m["diverged"] and m["diverged_at_s"] == 0.0 and len(run.t) == 0
    assert divergence_text(m).startswith("diverged at t = 0.000 s (Euler singularity")
    assert m["max_err_first_5s"] == m["rms_err"] == m["peak_thrust_n"] == math.inf


@pytest.mark.unit
def test_a_huge_disturbance_is_a_diverged_row_with_plots(tmp_path):
    run = simulate(Case("hover30", "nominal", True, 10.0), disturbance=1e3)
    m = run.metrics
    assert m["diverged"] and 0.0 < m["diverged_at_s"] < 1.0
    assert run.t[-1] < m["diverged_at_s"] <= run.t[-1] + 1e-3  # within the last step
    assert np.isfinite(run.pose).all() and np.isfinite(run.thrust).all()
    assert divergence_text(m) == f"diverged at t = {m['diverged_at_s']:.3f} s ({m['divergence']})"
    assert m["max_err_first_5s"] == m["max_err_last_5s"] == math.inf
    paths = write_plots(run, tmp_path)
    assert len(paths) == 3 and all(p.read_bytes()[:4] == b"\x89PNG" for p in paths)


@pytest.mark.slow
def test_the_whole_table_names_the_cases_that_diverge(capsys):
    # 10 s: every nominal disturbed case meets the singularity before 8.3 s
    assert main(["reproduce", "--duration", "10"]) == 0
    header, *rows = capsys.readouterr().out.splitlines()
    assert header.startswith("mission") and len(rows) == 24
    diverged = {tuple(r.split()[:2]) for r in rows if "diverged at t = " in r}
    assert diverged == {(m, "nominal") for m in ("hover30", "hover45", "hover60", "helix")}
    assert all("5 sin t" in r for r in rows if "diverged" in r)
    hover45 = next(r for r in rows if r.startswith("hover45  nominal   5 sin t"))
    assert "diverged at t = 7.1" in hover45 and "(Euler singularity" in hover45


@pytest.mark.unit
def test_json_rows_of_a_diverged_case(capsys):
    assert main(["reproduce", "--missions", "helix", "--laws", "nominal", "--duration", "10",
                 "--json"]) == 0
    def strict(name):
        raise ValueError(f"{name} is not JSON")

    clean, disturbed = json.loads(capsys.readouterr().out, parse_constant=strict)
    assert not clean["diverged"] and clean["diverged_at_s"] is None
    assert disturbed["diverged"] and 3.0 < disturbed["diverged_at_s"] < 4.0
    assert disturbed["max_err_5_10s"] is None and disturbed["rms_err"] is None
    assert disturbed["divergence"].startswith("Euler singularity")
