"""``dualduct report``: numbers against summary.json of the same run, plots decoded and checked
for content, damaged and foreign logs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from processes import SHARED_LOG_NAMES, dualduct, packet_offsets, shared_log

from autopilot.analysis.report import PLOTS, write_report

TRACKING_KEYS = ("samples", "rms_position_m", "max_position_m", "rms_attitude_deg",
                 "max_attitude_deg", "rms_attitude_axes_deg", "saturation_share",
                 "final_rho_hat")


# line colours each plot must show (thesis style: vehicle blue, reference red dashed,
# duct 1 blue, duct 2 green)
STYLES = {"attitude": "br", "position": "br", "tilts": "bg", "tilt_rates": "brg",
          "tilt_tracking": "brg", "thrust": "bg", "path3d": "br",
          "rho_hat": "b", "saturation": "r", "latency": "b"}


def colour_share(img: np.ndarray, rgb: tuple[float, float, float], tol: float = 0.25) -> float:
    """Share of pixels close to a colour."""
    return float(np.mean(np.all(np.abs(img[:, :, :3] - rgb) < tol, axis=2)))


def check_png(path: Path, lines: tuple[str, ...] = ("b",)) -> None:
    """A real PNG of figure size, not blank, with the line colours it should show."""
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 200 and img.shape[1] >= 400
    background = np.all(img[:, :, :3] > 0.97, axis=2)
    assert 0.03 < 1.0 - background.mean() < 0.9  # drawn on, not a solid block
    colours = {"b": (0.0, 0.0, 1.0), "r": (1.0, 0.0, 0.0), "g": (0.0, 0.5, 0.0)}
    for c in lines:
        assert colour_share(img, colours[c]) > 1e-4, f"{path.name}: no {c} line"


@pytest.mark.process
def test_report_numbers_are_the_summary_and_plots_are_real(flown_run, tmp_path):
    out = tmp_path / "report"
    r = dualduct("report", str(flown_run / "autopilot.tlog"), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    summary = json.loads((flown_run / "summary.json").read_text())
    for key in TRACKING_KEYS:
        assert report["tracking"][key] == pytest.approx(summary["metrics"][key], rel=1e-12), key
    assert report["reference"] == "mission" and report["shadow"]["match"]
    assert json.loads((out / "report.json").read_text())["tracking"] == report["tracking"]
    # logged rho_hat (float32 on the wire) agrees with the replayed estimate
    assert report["rho_hat"]["logged_final"] == pytest.approx(
        report["rho_hat"]["replayed_final"], rel=1e-6)
    per_channel = report["rho_hat"]["replayed_final_per_channel"]
    assert list(per_channel) == ["roll", "pitch", "yaw", "north", "east", "down"]
    assert max(per_channel.values()) == report["rho_hat"]["replayed_final"]
    # px4-1.13 (sim's default here) publishes LOCAL_POSITION_NED at 100 Hz, 3 ms off the
    # 250 Hz attitude grid: each state's position is 1 to 9 ms old, extrapolated
    age = report["position_age"]
    assert age["samples"] > 1000
    assert 1.0 <= age["median_ms"] <= 9.0 + 1e-6 and age["max_abs_ms"] <= 9.0 + 1e-6
    t = report["timing"]
    assert t["state_rate_hz"] == pytest.approx(summary["rate_hz"], rel=1e-6)
    assert 0 < t["command_latency_median_us"] <= t["command_latency_p95_us"] \
        <= t["command_latency_max_us"]
    a = report["actuators"]
    assert a["source"] == "logged" and 0.0 <= a["at_limit_share"] <= 1.0
    assert 0 < a["mean_thrust_n"][0] < a["peak_thrust_n"]
    assert report["settling"] and report["settling"][0]["position_s"] is not None
    assert sorted(report["plots"]) == sorted(f"{p}.png" for p in PLOTS)
    for name in PLOTS:
        check_png(out / f"{name}.png", STYLES[name])


def test_write_report_for_dualduct_sim(flown_run, tmp_path):
    folder = tmp_path / "run"
    shutil.copytree(flown_run, folder)
    summary = json.loads((folder / "summary.json").read_text())
    report = write_report(folder / "autopilot.tlog", folder)
    assert report["tracking"]["rms_position_m"] == pytest.approx(
        summary["metrics"]["rms_position_m"], rel=1e-12)
    assert (folder / "report.json").exists() and (folder / "attitude.png").exists()


@pytest.mark.process
def test_report_of_a_damaged_log_covers_the_rest(flown_run, tmp_path):
    path = flown_run / "autopilot.tlog"
    blob = path.read_bytes()
    offsets = packet_offsets(path)
    rng = np.random.default_rng(3)
    shutil.copy(flown_run / "summary.json", tmp_path / "summary.json")
    a = offsets[len(offsets) // 2] + 8 + 6
    damaged = tmp_path / "autopilot.tlog"
    damaged.write_bytes(blob[:a] + rng.integers(0, 256, 400, dtype=np.uint8).tobytes()
                        + blob[a:offsets[-3] + 8 + 2])
    out = tmp_path / "plots"
    r = dualduct("report", str(damaged), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    dmg = report["log"]["damage"]
    assert dmg["skipped_regions"] == 1 and dmg["truncated_bytes"] > 0
    full = json.loads((flown_run / "summary.json").read_text())["metrics"]
    assert abs(report["tracking"]["samples"] - full["samples"]) <= 2
    assert report["tracking"]["rms_position_m"] == pytest.approx(full["rms_position_m"],
                                                                 rel=0.05)
    check_png(out / "position.png", ("b", "r"))


@pytest.mark.process
@pytest.mark.parametrize("name", SHARED_LOG_NAMES)
def test_every_shared_log_reports_or_names_what_it_lacks(name, tmp_path):
    path = shared_log(name)
    out = tmp_path / "out"
    r = dualduct("report", str(path), "--out", str(out), "--json")
    assert "Traceback" not in r.stderr
    if name == "mavlink_log_tlog_data_0.tlog":
        assert r.returncode == 2 and "LOCAL_POSITION_NED" in r.stderr
        return
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["reference"] == "hold" and report["tracking"]["samples"] >= 10
    assert "latency.png" not in report["plots"]  # no timed commands in foreign logs
    # nor servo feedback: no commanded against achieved tilts, and the report says why
    assert "tilt_tracking.png" not in report["plots"]
    assert "no servo feedback" in report["actuators"]["tilt_tracking"]["note"]
    for name_png in report["plots"]:
        check_png(out / name_png, STYLES[name_png[:-4]])
