"""``dualduct campaign`` end to end: a process pool, an embedded Dask LocalCluster and a Dask
scheduler and worker started here on 127.0.0.1 give the same table; an interrupted campaign
resumes; ``--replay-run`` flies runs again over MAVLink lockstep SITL with the same metrics."""

from __future__ import annotations

import csv
import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from processes import ENV, ROOT, dualduct, short_mission, stop

pytestmark = pytest.mark.process

METRICS = ("rms_position_m", "max_position_m", "rms_attitude_deg", "max_attitude_deg",
           "final_rho_hat", "passed")


def _spec(tmp: Path, seed: int = 7) -> Path:
    short_mission(tmp)
    spec = {"name": "short", "mission": "short_hover.yaml", "runs": 3, "seed": seed,
            "laws": {"adaptive": {}, "nominal": {"law": "nominal"}},
            "parameters": {"mass_scale": {"uniform": [0.85, 1.15]},
                           "com_s_m": {"uniform": [-0.02, 0.02]},
                           "sensor_latency_s": {"uniform": [0.0, 0.01]},
                           "gust_m_s": {"uniform": [0.0, 3.0]},
                           "gust_start_s": {"value": 3.5}}}
    path = tmp / f"spec{seed}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _table(folder: Path) -> dict[tuple[str, str], tuple[str, ...]]:
    with (folder / "results.csv").open() as f:
        return {(r["index"], r["law"]): tuple(r[k] for k in METRICS) for r in csv.DictReader(f)}


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(300)
def test_local_runs_resume_and_dask_give_the_same_table(tmp_path):
    spec = _spec(tmp_path)
    first = tmp_path / "pool"
    r = dualduct("campaign", str(spec), "--out", str(first), "--workers", "2")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "6 runs flown" in r.stdout and "95 % CI" in r.stdout
    table = _table(first)
    assert len(table) == 6
    summary = json.loads((first / "summary.json").read_text())
    assert set(summary["laws"]) == {"adaptive", "nominal"}
    assert summary["paired"][0]["runs"] == 3
    for name in ("error_cdf.png", "pass_rate.png", "scatter.png"):
        assert (first / name).stat().st_size > 5000

    # interrupted after two rows, in the middle of the third
    lines = (first / "results.csv").read_text().splitlines(keepends=True)
    (first / "results.csv").write_text("".join(lines[:3]) + lines[3][:20])
    r = dualduct("campaign", str(spec), "--out", str(first), "--workers", "2")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "4 runs flown" in r.stdout
    assert _table(first) == table

    r = dualduct("campaign", str(_spec(tmp_path, seed=8)), "--out", str(first))
    assert r.returncode == 2 and "another campaign" in r.stderr

    local = tmp_path / "local-dask"
    r = dualduct("campaign", str(spec), "--out", str(local), "--executor", "dask",
                 "--workers", "1", "--json", "--no-plots")
    assert r.returncode == 0, r.stderr[-2000:]
    assert _table(local) == table

    port = _free_tcp_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = [(tmp_path / n).open("w") for n in ("scheduler.out", "worker.out")]
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
         "--no-dashboard"], stdout=logs[0], stderr=subprocess.STDOUT, env=ENV, cwd=ROOT)
    worker = subprocess.Popen(
        [sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1",
         "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
        stdout=logs[1], stderr=subprocess.STDOUT, env=ENV, cwd=ROOT)
    try:
        cluster = tmp_path / "cluster"
        r = dualduct("campaign", str(spec), "--out", str(cluster), "--scheduler", address,
                     "--json", timeout=180)
        assert r.returncode == 0, r.stderr[-2000:]
        assert json.loads(r.stdout)["flown"] == 6
        assert _table(cluster) == table
    finally:
        for proc in (worker, scheduler):  # SIGTERM: the nanny stops its worker process too
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                stop(proc)
        for f in logs:
            f.close()


@pytest.mark.timeout(300)
def test_replay_run_reproduces_the_metrics_over_mavlink(tmp_path):
    spec = _spec(tmp_path)
    for index, law in ((0, "adaptive"), (2, "nominal")):
        r = dualduct("campaign", str(spec), "--out", str(tmp_path / "c"), "--replay-run",
                     str(index), "--law", law, "--json", timeout=180)
        assert r.returncode == 0, r.stderr[-2000:] + r.stdout[-2000:]
        out = json.loads(r.stdout)
        assert out["match"] and out["max_difference"] <= 1e-6
        assert out["mavlink_completed"]
        assert out["in_process"]["rms_position_m"] == out["mavlink"]["rms_position_m"]
        ages = ("state_age_median_ms", "state_age_max_ms")  # the draw's sensor latency
        assert [out["in_process"][k] for k in ages] == [out["mavlink"][k] for k in ages]
        assert out["in_process"]["state_age_max_ms"] == \
            pytest.approx(out["draw"]["sensor_latency_s"] * 1000, abs=4.0)
        assert (Path(out["folder"]) / "autopilot.tlog").exists()


@pytest.mark.timeout(300)
def test_the_shipped_spec_runs_with_no_flags_but_a_folder(tmp_path):
    r = dualduct("campaign", "campaigns/pitch_hover_30.yaml", "--runs", "1", "--out",
                 str(tmp_path / "shipped"))
    assert r.returncode == 0, r.stderr[-2000:]
    assert "adaptive: " in r.stdout and "nominal: " in r.stdout
    assert len(_table(tmp_path / "shipped")) == 2


def test_bad_flags_exit_2(tmp_path):
    spec = _spec(tmp_path)
    for flags, text in ((["--runs", "0"], "--runs"), (["--scheduler", "127.0.0.1:1"], "tcp://"),
                        (["--replay-run", "9"], "--replay-run"),
                        (["--replay-run", "0", "--law", "pid"], "--law")):
        r = dualduct("campaign", str(spec), "--out", str(tmp_path / "x"), *flags)
        assert r.returncode == 2 and text in r.stderr, (flags, r.stderr)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"mission": "short_hover.yaml",
                                   "parameters": {"mass_scale": {"uniform": [2, 1]}}}))
    r = dualduct("campaign", str(bad))
    assert r.returncode == 2 and "parameters.mass_scale.uniform" in r.stderr
