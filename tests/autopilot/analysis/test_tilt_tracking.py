"""Commanded against achieved tilts (autopilot.analysis.tilt_tracking): the metrics on servos
of known motion, a real SITL run's servo feedback, and logs that have none."""

from __future__ import annotations

import json

import numpy as np
import pytest
from processes import dualduct, read_tlog, shared_log

from autopilot.analysis.report import build_report
from autopilot.analysis.tilt_tracking import TiltTracking, servo_tracking_metrics
from autopilot.cli.logs import _print_report
from autopilot.flight.metrics import TILTS
from autopilot.logs import read_log
from autopilot.vehicle.actuators import denormalize
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.protocol import SERVO_FEEDBACK_ACTIVE

P = 0.004  # s, control period of the synthetic samples (250 Hz)
SLEW = np.array([300.0, 300.0, 300.0, 300.0])  # deg/s
N = 50


def step_response(step_deg: float, tau_s: float, slew_deg_s: float) -> TiltTracking:
    """alpha1 commanded from 0 to ``step_deg`` at sample 5, its servo a first-order lag
    ``tau_s`` limited to ``slew_deg_s``, as the SITL's feedback samples it: each sample holds
    the command applied over the period before it and the position at its end. The other
    tilts hold 0; ten ground samples (fans idle, 20 deg off) come first."""
    cmd = np.zeros((N, 4))
    cmd[5:, 0] = step_deg
    ach = np.zeros((N, 4))
    x, decay = 0.0, np.exp(-P / tau_s) if tau_s > 0 else 0.0
    for i in range(1, N):
        x += np.clip((cmd[i, 0] - x) * (1.0 - decay), -slew_deg_s * P, slew_deg_s * P)
        ach[i, 0] = x
    ground_cmd, ground_ach = np.full((10, 4), 20.0), np.zeros((10, 4))
    t = np.arange(N + 10) * P
    airborne = np.r_[np.zeros(10, dtype=bool), np.ones(N, dtype=bool)]
    return TiltTracking(t, np.r_[ground_cmd, cmd], np.r_[ground_ach, ach], airborne)


def test_a_slew_limited_step_gives_its_known_lag_and_rate_limited_share():
    # no lag: the servo closes 1.2 deg per 4 ms period at 300 deg/s; the 10 deg step leaves
    # gaps 8.8, 7.6, ..., 0.4 deg on the 8 samples after it, and 8 intervals at the slew rate
    m = servo_tracking_metrics(step_response(10.0, 0.0, 300.0), SLEW, P)
    gaps = 10.0 - 1.2 * np.arange(1, 9)
    assert m["samples"] == N  # the ground samples' 20 deg gaps are not counted
    assert m["error_rms_deg"]["alpha1"] == pytest.approx(np.sqrt(np.sum(gaps ** 2) / N),
                                                         rel=1e-9)
    assert m["error_max_deg"]["alpha1"] == pytest.approx(8.8, rel=1e-9)
    assert m["servo_rate_limited_share_per_tilt"]["alpha1"] == pytest.approx(8 / (N - 1))
    assert m["servo_rate_limited_share"] == pytest.approx(8 / (N - 1))
    for other in TILTS[1:]:
        assert m["error_max_deg"][other] == 0.0
        assert m["servo_rate_limited_share_per_tilt"][other] == 0.0
    assert m["feedback_rate_hz"] == pytest.approx(250.0) and "note" not in m


def test_a_lagging_servo_below_its_slew_rate_is_not_rate_limited():
    # 1 deg through a 30 ms lag: 0.125 deg in the first period, well under the 1.2 deg the
    # slew rate allows: a gap, but never rate-limited
    m = servo_tracking_metrics(step_response(1.0, 0.03, 300.0), SLEW, P)
    assert m["error_max_deg"]["alpha1"] == pytest.approx(np.exp(-P / 0.03), rel=1e-9)
    assert m["servo_rate_limited_share"] == 0.0
    # the same servo with a 20 deg/s slew rate (0.08 deg per period) is rate-limited first
    slow = servo_tracking_metrics(step_response(1.0, 0.03, 20.0), np.full(4, 20.0), P)
    assert slow["servo_rate_limited_share"] > 0.0


def test_sparse_feedback_is_noted():
    tracking = step_response(10.0, 0.0, 300.0)
    sparse = TiltTracking(tracking.t[::25], tracking.commanded[::25], tracking.achieved[::25],
                          tracking.airborne[::25])
    m = servo_tracking_metrics(sparse, SLEW, P)
    assert "sparser than the 4 ms control steps" in m["note"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["test.BIN", "pyulog_sample_px4_events.ulg"])
def test_a_real_flight_controllers_log_has_no_tilt_tracking_and_says_why(name, tmp_path,
                                                                         capsys):
    report = build_report(shared_log(name), tmp_path)
    assert "tilt_tracking.png" not in report["plots"]
    assert not (tmp_path / "tilt_tracking.png").exists() and (tmp_path / "tilts.png").exists()
    note = report["actuators"]["tilt_tracking"]["note"]
    assert note.startswith("no servo feedback in this ")
    _print_report(report, None)
    assert "tilt tracking: not reported (no servo feedback" in capsys.readouterr().out


@pytest.mark.process
def test_a_sitl_run_reports_how_its_tilt_servos_follow(flown_run, tmp_path):
    """The short mission's servo feedback, at the control rate because ``dualduct sim`` asks
    for it, checked against the tlog as pymavlink itself reads it."""
    log = flown_run / "autopilot.tlog"
    out = tmp_path / "report"
    r = dualduct("report", str(log), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    tt = report["actuators"]["tilt_tracking"]
    summary = json.loads((flown_run / "summary.json").read_text())
    assert tt["feedback_rate_hz"] == pytest.approx(summary["rate_hz"], rel=1e-6)
    assert "note" not in tt and "tilt_tracking.png" in report["plots"]
    assert any("servo feedback (ACTUATOR_OUTPUT_STATUS) at 250 Hz" in e
               for e in summary["events"])
    # each sample holds the command answering the state one period before it (as logged),
    # and the servo's position then
    data = read_log(log)
    fb, cmds = data.servo_feedback, data.commands
    assert fb is not None and cmds is not None
    by_key = {int(k): c for k, c in zip(cmds.key, cmds.controls, strict=True)}
    period_ms = round(1000.0 / summary["rate_hz"])
    paired = [(a, by_key[round(t * 1000) - period_ms]) for t, a in zip(fb.t, fb.applied,
                                                                       strict=True)
              if round(t * 1000) - period_ms in by_key]
    assert len(paired) >= len(fb) - 1
    assert all(np.array_equal(a, c) for a, c in paired)
    # the errors recomputed from pymavlink's own reading of the messages
    airframe = load_airframe("default")
    rows = [m.actuator for m in read_tlog(log) if m.get_type() == "ACTUATOR_OUTPUT_STATUS"
            and m.active == SERVO_FEEDBACK_ACTIVE and (m.actuator[0] > 1e-6
                                                        or m.actuator[1] > 1e-6)]
    assert len(rows) == tt["samples"] > 1000
    cmd = np.degrees([[*c.alpha, *c.beta] for c in (denormalize(tuple(a[:6]), airframe)
                                                    for a in rows)])
    err = cmd - np.degrees([a[8:12] for a in rows])
    for i, name in enumerate(TILTS):
        assert tt["error_rms_deg"][name] == pytest.approx(np.sqrt(np.mean(err[:, i] ** 2)),
                                                          rel=1e-9)
        assert tt["error_max_deg"][name] == pytest.approx(np.abs(err[:, i]).max(), rel=1e-9)
        assert 0.0 < tt["error_rms_deg"][name] < tt["error_max_deg"][name]
    # gentle commands (the summary's p99 rate well under the slew rate): no servo at its limit
    assert summary["metrics"]["tilt_rate_p99_share"] < 0.9
    assert tt["servo_rate_limited_share"] == 0.0
