"""The thesis's results, reproduced on the control model (issue 2 acceptance)."""

import json
import subprocess
import sys

import pytest

from autopilot.analysis.reproduce import Case, simulate


@pytest.fixture(scope="module")
def hover30():
    return {(law, dist): simulate(Case("hover30", law, dist)).metrics
            for law in ("nominal", "robust", "adaptive") for dist in (False, True)}


def test_nominal_converges_without_disturbance(hover30):
    assert hover30[("nominal", False)]["max_err_last_5s"] < 1e-6


def test_adaptive_rejects_the_thesis_disturbance(hover30):
    nominal, adaptive = hover30[("nominal", True)], hover30[("adaptive", True)]
    assert adaptive["max_err_last_5s"] * 10 < nominal["max_err_last_5s"]
    assert adaptive["max_err_last_5s"] < adaptive["max_err_5_10s"]  # keeps shrinking
    assert adaptive["max_err_last_5s"] < 1e-2 * adaptive["max_err_first_5s"]


def test_robust_stays_inside_its_ultimate_bound():
    run = simulate(Case("hover45", "robust", True))
    settled = run.t > 5.0
    assert run.q_norm[settled].max() <= 1.0  # the bound r it was designed for
    assert run.q_norm[:100].max() > 1.0  # and it did start outside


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
