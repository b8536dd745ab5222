"""The campaign's figures, written as PNGs in its folder (Agg, via ``autopilot.analysis.plots``).

* ``error_cdf.png``: the empirical CDF of the RMS position and attitude errors, one line per
  law, with the acceptance limits;
* ``pass_rate.png``: the pass rate against each varied parameter
  (:func:`harness.campaign.summary.binned_pass_rate`, one line per law);
* ``scatter.png``: the runs of the first law over the two most influential parameters
  (:func:`harness.campaign.summary.influence`), passed and failed apart, trim-infeasible draws
  circled;
* ``estimate_vs_bound.png`` (campaigns with an injected disturbance and the per-channel
  adaptive law): each law's settled rho_hat_j against the bound |M^-1 d|_j and, below, what it
  fell to after the disturbance stopped (:mod:`harness.campaign.adaptation`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.analysis.plots import plt, save
from harness.campaign.adaptation import CHANNELS
from harness.campaign.summary import binned_pass_rate, trim_state


def _column(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows], dtype=float)


def error_cdf(rows: list[dict[str, Any]], laws: list[str], limits: tuple[float, float],
              path: Path) -> Path:
    """Empirical CDFs of RMS position [cm] and attitude [deg] per law."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, key, scale, unit, limit in ((axes[0], "rms_position_m", 100.0, "cm", limits[0]),
                                        (axes[1], "rms_attitude_deg", 1.0, "deg", limits[1])):
        for law in laws:
            x = np.sort(_column([r for r in rows if r["law"] == law], key)) * scale
            x = np.where(np.isfinite(x), x, np.nan)
            ax.step(x, np.arange(1, len(x) + 1) / max(len(x), 1), where="post", label=law)
        if math.isfinite(limit):
            ax.axvline(limit * scale, color="r", ls="--", lw=1, label="acceptance")
        ax.set_xscale("log")
        ax.set_xlabel(f"RMS {key.split('_')[1]} error [{unit}]")
        ax.set_ylabel("share of runs")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    return save(fig, path)


def pass_rate(rows: list[dict[str, Any]], laws: list[str], varied: list[str],
              path: Path) -> Path:
    """Pass rate against each varied parameter, equal-count bins."""
    n = max(1, len(varied))
    cols = min(3, n)
    fig, axes = plt.subplots(math.ceil(n / cols), cols, figsize=(4.2 * cols,
                                                                 3.0 * math.ceil(n / cols)),
                             squeeze=False)
    for ax, name in zip(axes.flat, varied, strict=False):
        for law in laws:
            sub = [r for r in rows if r["law"] == law]
            centres, rates = binned_pass_rate(_column(sub, name), _column(sub, "passed"))
            ax.plot(centres, rates, "o-", label=law)
        ax.set_xlabel(name)
        ax.set_ylabel("pass rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(varied):]:
        ax.set_visible(False)
    axes.flat[0].legend(loc="best", fontsize=8)
    return save(fig, path)


def scatter(rows: list[dict[str, Any]], law: str, pair: tuple[str, str], path: Path) -> Path:
    """The first law's runs over two parameters, passed and failed apart."""
    sub = [r for r in rows if r["law"] == law]
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    ok = _column(sub, "passed").astype(bool)
    x, y = _column(sub, pair[0]), _column(sub, pair[1])
    infeasible = np.array([trim_state(r) is False for r in sub], dtype=bool)
    ax.scatter(x[ok], y[ok], s=12, c="tab:green", label="passed")
    ax.scatter(x[~ok], y[~ok], s=16, c="tab:red", marker="x", label="failed")
    if infeasible.any():
        ax.scatter(x[infeasible], y[infeasible], s=60, facecolors="none", edgecolors="0.4",
                   lw=0.8, label="trim-infeasible draw")
    ax.set_xlabel(pair[0])
    ax.set_ylabel(pair[1])
    ax.set_title(f"{law}: the two most influential parameters")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return save(fig, path)


def estimate_vs_bound(rows: list[dict[str, Any]], laws: list[str], factor: float | None,
                      path: Path) -> Path:
    """Settled estimate (top) and estimate after the stop (bottom) against the bound, per law.

    ``factor`` draws the line rho = factor x bound (the missions' ``leakage_factor``).
    """
    fig, axes = plt.subplots(2, len(laws), figsize=(4.2 * len(laws), 7.0), squeeze=False)
    for col, law in enumerate(laws):
        sub = [r for r in rows if r["law"] == law]
        top, bottom = axes[0, col], axes[1, col]
        peak = 0.0
        for ch in CHANNELS:
            b = _column(sub, f"bound_{ch}")
            peak = max(peak, float(np.nanmax(b)) if b.size else 0.0)
            top.plot(b, _column(sub, f"rho_hat_{ch}"), ".", ms=3, label=ch)
            bottom.plot(b, _column(sub, f"rho_hat_after_{ch}"), ".", ms=3, label=ch)
        for ax in (top, bottom):
            ax.plot([0.0, peak], [0.0, peak], "k:", lw=1, label="= bound")
            if factor is not None:
                ax.plot([0.0, peak], [0.0, factor * peak], "k--", lw=1,
                        label=f"{factor:g} x bound")
            ax.grid(True, alpha=0.3)
            ax.set_xlabel("bound |M^-1 d|_j [rad/s^2, m/s^2]")
        top.set_title(f"{law}: while d acts")
        bottom.set_title(f"{law}: after d stopped")
        top.set_ylabel("rho_hat_j, settled")
        bottom.set_ylabel("rho_hat_j, end of the scored windows")
    axes[0, 0].legend(loc="upper left", fontsize=7)
    return save(fig, path)
