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


def actuator_figure(t: np.ndarray, thrust: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
                    title: str) -> plt.Figure:
    """Longitudinal tilts, lateral tilts and thrusts of both ducts (thesis Figs 6-11)."""
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.6), sharex=True)
    for data, ax, label in ((np.degrees(alpha), axes[0], "alpha [deg]"),
                            (np.degrees(beta), axes[1], "beta [deg]"),
                            (thrust, axes[2], "thrust [N]")):
        ax.plot(t, data[:, 0], "b-", label="right duct (1)")
        ax.plot(t, data[:, 1], "g-", label="left duct (2)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return fig
