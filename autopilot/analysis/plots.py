"""Thesis-style figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ANGLE_NAMES = ("roll", "pitch", "yaw")
AXIS_NAMES = ("north", "east", "down")


def save(fig: plt.Figure, path: Path) -> Path:
    """Write a figure as PNG and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def tracking_figure(t: np.ndarray, actual: np.ndarray, reference: np.ndarray, names: tuple,
                    unit: str, title: str) -> plt.Figure:
    """One panel per axis: actual vs reference."""
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.2 * len(names)), sharex=True)
    for i, ax in enumerate(np.atleast_1d(axes)):
        ax.plot(t, reference[:, i], "r--", label="reference")
        ax.plot(t, actual[:, i], "b-", label="vehicle")
        ax.set_ylabel(f"{names[i]} [{unit}]")
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].set_title(title)
    np.atleast_1d(axes)[0].legend(loc="best", fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    return fig


DUCT_STYLES = (("b-", "right duct (1)"), ("g-", "left duct (2)"))


def _duct_panel(ax: plt.Axes, t: np.ndarray, data: np.ndarray, ylabel: str) -> None:
    """Both ducts' values of one actuator on one panel."""
    for i, (style, label) in enumerate(DUCT_STYLES):
        ax.plot(t, data[:, i], style, label=label)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _finish(axes: np.ndarray, title: str, legend: bool = True) -> None:
    axes = np.atleast_1d(axes)
    axes[0].set_title(title)
    if legend:
        axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")


def actuator_figure(t: np.ndarray, thrust: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
                    title: str) -> plt.Figure:
    """Longitudinal tilts, lateral tilts and thrusts of both ducts (thesis Figs 6-11)."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.6), sharex=True)
    _duct_panel(axes[0], t, np.degrees(alpha), "alpha [deg]")
    _duct_panel(axes[1], t, np.degrees(beta), "beta [deg]")
    _duct_panel(axes[2], t, thrust, "thrust [N]")
    _finish(axes, title)
    return fig


def tilt_figure(t: np.ndarray, alpha: np.ndarray, beta: np.ndarray, limits_deg: tuple,
                title: str) -> plt.Figure:
    """Longitudinal (alpha) and lateral (beta) tilts of both ducts with their range limits.

    Parameters
    ----------
    t : ndarray
        Time [s].
    alpha, beta : ndarray, shape (N, 2)
        Tilts [rad] of ducts 1 and 2.
    limits_deg : tuple
        ``((alpha_min, alpha_max), (beta_min, beta_max))`` [deg], drawn as grey lines.
    title : str
    """
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.6), sharex=True)
    for ax, data, label, lim in ((axes[0], alpha, "alpha (longitudinal) [deg]", limits_deg[0]),
                                 (axes[1], beta, "beta (lateral) [deg]", limits_deg[1])):
        _duct_panel(ax, t, np.degrees(data), label)
        for y in lim:
            ax.axhline(y, color="0.5", lw=0.8, ls=":")
    _finish(axes, title)
    return fig


TILT_LABELS = ("alpha1 (right)", "alpha2 (left)", "beta1 (right)", "beta2 (left)")
TILT_STYLES = ("b-", "g-", "m-", "c-")


def _view_with_limits(ax: plt.Axes, data: np.ndarray, limits: tuple[float, float]) -> None:
    """Y range around the data; a range limit is drawn and shown once the data come near it
    (at full range a 1 deg servo lag would not be visible)."""
    lo, hi = float(np.nanmin(data)), float(np.nanmax(data))
    pad = max(1.0, 0.2 * (hi - lo))
    view = [lo - pad, hi + pad]
    for y in limits:
        ax.axhline(y, color="0.5", lw=0.8, ls=":")
        if view[0] - 2 * pad <= y <= view[1] + 2 * pad:
            view = [min(view[0], y - 0.5 * pad), max(view[1], y + 0.5 * pad)]
    ax.set_ylim(*view)
    ax.text(0.99, 0.04, f"range {limits[0]:g} .. {limits[1]:g} deg", transform=ax.transAxes,
            ha="right", va="bottom", fontsize=7, color="0.4")


def tilt_tracking_figure(t: np.ndarray, commanded: np.ndarray, achieved: np.ndarray,
                         limits_deg: tuple, title: str) -> plt.Figure:
    """Each duct tilt's command against the servo's actual position, and their difference.

    Parameters
    ----------
    t : ndarray
        Time [s].
    commanded, achieved : ndarray, shape (N, 4)
        alpha1, alpha2, beta1, beta2 [deg]: the command applied and the servo's position.
    limits_deg : tuple
        ``(minimum, maximum)`` [deg] per tilt, drawn as grey lines when the tilt comes near.
    title : str
    """
    fig, axes = plt.subplots(5, 1, figsize=(7, 9.4), sharex=True)
    for i, ax in enumerate(axes[:4]):
        ax.plot(t, commanded[:, i], "r--", label="commanded")
        ax.plot(t, achieved[:, i], "b-", lw=0.9, label="achieved (servo)")
        _view_with_limits(ax, np.concatenate([commanded[:, i], achieved[:, i]]), limits_deg[i])
        ax.set_ylabel(f"{TILT_LABELS[i]} [deg]")
        ax.grid(True, alpha=0.3)
    for i, style in enumerate(TILT_STYLES):
        axes[4].plot(t, commanded[:, i] - achieved[:, i], style, lw=0.8, label=TILT_LABELS[i])
    axes[4].set_ylabel("cmd - achieved [deg]")
    axes[4].grid(True, alpha=0.3)
    axes[4].legend(loc="best", fontsize=7, ncol=4)
    _finish(axes, title)
    axes[0].title.set_fontsize(10)  # long mission names
    return fig


def thrust_figure(t: np.ndarray, thrust: np.ndarray, maximum: float, title: str) -> plt.Figure:
    """Thrust of both ducts [N] with the thrust limit."""
    fig, ax = plt.subplots(1, 1, figsize=(7, 2.8))
    _duct_panel(ax, t, thrust, "thrust [N]")
    ax.axhline(maximum, color="0.5", lw=0.8, ls=":", label="limit")
    _finish(np.array([ax]), title)
    return fig


def path_figure(position: np.ndarray, reference: np.ndarray | None, title: str) -> plt.Figure:
    """3-D path (north, east, up) of the vehicle and the reference, like the thesis helix."""
    fig = plt.figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(position[:, 0], position[:, 1], -position[:, 2], "b-", label="vehicle")
    if reference is not None:  # dashed on top, so a well-tracked reference stays visible
        ax.plot(reference[:, 0], reference[:, 1], -reference[:, 2], "r--", label="reference")
        ax.scatter([reference[-1, 0]], [reference[-1, 1]], [-reference[-1, 2]], color="r",
                   marker="x", s=40, label="reference end")
    ax.scatter([position[0, 0]], [position[0, 1]], [-position[0, 2]], color="k", s=12,
               label="start")
    ax.set_xlabel("north [m]")
    ax.set_ylabel("east [m]")
    ax.set_zlabel("up [m]")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return fig


def series_figure(t: np.ndarray, series: dict[str, np.ndarray], ylabel: str,
                  title: str, styles: tuple[str, ...] = ("b-", "r--", "g-", "k:"),
                  ) -> plt.Figure:
    """One panel of named time series (e.g. rho_hat logged and replayed), drawn in
    ``styles`` in order and in matplotlib's colour cycle beyond them."""
    fig, ax = plt.subplots(1, 1, figsize=(7, 2.8))
    for i, (label, values) in enumerate(series.items()):
        ax.plot(t if len(t) == len(values) else np.linspace(t[0], t[-1], len(values)), values,
                styles[i] if i < len(styles) else f"C{i % 10}-", label=label,
                lw=1.0 if i >= 2 else 1.5)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    _finish(np.array([ax]), title)
    return fig


def saturation_figure(t: np.ndarray, at_limit: np.ndarray, saturated: np.ndarray,
                      names: tuple, title: str, window_s: float = 1.0) -> plt.Figure:
    """Share of time at the limit per actuator, and the allocation's saturation flag.

    Parameters
    ----------
    t : ndarray
        Time [s].
    at_limit : ndarray of bool, shape (N, 6)
        Command at its range limit, per channel.
    saturated : ndarray of bool, shape (N,)
        Allocation had to degrade the wanted wrench.
    names : tuple of str
        Channel names.
    title : str
    window_s : float
        Length of the moving share window [s].
    """
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.6), sharex=True)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    n = min(max(1, int(round(window_s / dt)) if dt > 0 else 1), max(1, len(t)))
    kernel = np.ones(n) / n
    for i, name in enumerate(names):
        axes[0].plot(t, 100.0 * np.convolve(at_limit[:, i].astype(float), kernel, "same"),
                     label=name)
    axes[0].set_ylabel(f"at limit [% of {window_s:g} s]")
    axes[0].set_ylim(-5, 105)
    axes[0].grid(True, alpha=0.3)
    axes[1].fill_between(t, 0, saturated.astype(float), step="mid", color="r", alpha=0.6,
                         label="allocation saturated")
    axes[1].set_ylabel("saturated")
    axes[1].set_ylim(-0.05, 1.05)
    axes[1].grid(True, alpha=0.3)
    axes[1].legend(loc="best", fontsize=8)
    _finish(axes, title)
    axes[0].legend(loc="best", fontsize=8, ncol=3)
    return fig


def histogram_figure(values: np.ndarray, xlabel: str, title: str) -> plt.Figure:
    """Histogram with median and 95th percentile marked (loop timing)."""
    fig, ax = plt.subplots(1, 1, figsize=(7, 2.8))
    hi = float(np.percentile(values, 99.5))
    ax.hist(np.clip(values, None, hi), bins=60, color="b")
    for q, style, label in ((50, "r--", "median"), (95, "k:", "95 %")):
        v = float(np.percentile(values, q))
        ax.axvline(v, color=style[0], ls=style[1:], label=f"{label} {v:.0f}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("count")
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return fig
