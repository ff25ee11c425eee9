"""Plots people would rather look at than read: trajectories of a run.

Drawn on `matplotlib.figure.Figure` and saved directly (no pyplot): importing this module
switches no backend, so a notebook's inline plots keep working.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure


def plot_trajectory(ep, path: Path, title: str = "") -> None:
    """Forward position, base height and uprightness against time, one line per env."""
    fig = Figure(figsize=(7, 6))
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(ep.time_s, ep.base_pos[..., 0])
    axes[0].set_ylabel("base x [m]")
    axes[1].plot(ep.time_s, ep.base_pos[..., 2])
    axes[1].axhline(ep.fall_height_m, color="r", ls="--", lw=0.8, label="fall height")
    axes[1].set_ylabel("base z [m]")
    axes[1].legend(loc="lower right", fontsize=8)
    axes[2].plot(ep.time_s, ep.up_z)
    axes[2].axhline(0.5, color="r", ls="--", lw=0.8)
    axes[2].set_ylabel("up-vector z")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_boards(rows: list[dict], path: Path) -> None:
    """Speed per board, fallen boards in red."""
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
    names = [r["board"] for r in rows]
    colors = ["tab:red" if r["falls"] else "tab:blue" for r in rows]
    ax.bar(names, [r["speed_cm_s"] for r in rows], color=colors)
    ax.axhline(1.2, color="gray", ls=":", lw=1, label="Phase I metric 1.2 cm/s")
    ax.axhline(7.2, color="gray", ls="--", lw=1, label="Phase III metric 7.2 cm/s")
    ax.set_ylabel("forward speed [cm/s]")
    ax.set_title("trot per board (red: fell)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
