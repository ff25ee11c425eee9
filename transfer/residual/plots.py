"""Plots of `s2r residual eval`: error against horizon, per joint, per contact mode, per body.

    paths = plot_report(report, out_dir)    # report: transfer.residual.diagnostics.compare

One line or bar group per method (persistence, nominal, identified, residual), in the
same colours in every figure. Files: `open_loop.png` (joint position [rad] and base
position [m] error against horizon), `per_joint.png` (one-step joint velocity error),
`contact.png` (one-step error of each foot's leg by contact mode), `per_body.png` (body
position error at the end of the open-loop window). Figures are `matplotlib.figure.Figure`
objects saved directly: no pyplot, no backend switch at import.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from transfer.residual.diagnostics import MODES

COLORS = {"persistence": "tab:gray", "nominal": "tab:red", "identified": "tab:orange", "residual": "tab:blue"}


def _color(name: str) -> str | None:
    return COLORS.get(name)


def _bars(ax, groups: list[str], series: dict[str, list[float | None]], ylabel: str) -> None:
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(groups))
    for k, (name, values) in enumerate(series.items()):
        v = [np.nan if e is None else e for e in values]
        ax.bar(x + (k - (len(series) - 1) / 2) * width, v, width, label=name, color=_color(name))
    ax.set_xticks(x, groups, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)


def plot_report(report: dict, out: Path) -> list[Path]:
    out = Path(out)
    paths = []
    methods = list(report)
    fig = Figure(figsize=(10, 3.6))
    axes = fig.subplots(1, 2)
    for name in methods:
        ol = report[name]["open_loop"]
        t = ol["horizon_s"]
        if ol.get("curve_joint_pos_rad"):
            axes[0].plot(t, ol["curve_joint_pos_rad"], label=name, color=_color(name))
        if ol.get("curve_base_pos_m"):
            axes[1].plot(t, ol["curve_base_pos_m"], label=name, color=_color(name))
    axes[0].set_ylabel("joint position error [rad]")
    axes[1].set_ylabel("base position error [m]")
    for ax in axes:
        ax.set_xlabel("open-loop horizon [s]")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.tight_layout()
    paths.append(out / "open_loop.png")
    fig.savefig(paths[-1], dpi=110)

    joints = list(report[methods[0]]["one_step"]["per_joint_vel_rad_s"])
    fig = Figure(figsize=(10, 3.4))
    ax = fig.subplots()
    _bars(ax, joints, {m: [report[m]["one_step"]["per_joint_vel_rad_s"][j] for j in joints] for m in methods},
          "one-step joint velocity error [rad/s]")
    fig.tight_layout()
    paths.append(out / "per_joint.png")
    fig.savefig(paths[-1], dpi=110)

    contact = report[methods[0]]["one_step"].get("contact")
    if contact:
        groups = [f"{foot} {mode}" for foot in contact for mode in MODES]
        series = {m: [report[m]["one_step"]["contact"][f][mode]["joint_vel_rad_s"] for f in contact for mode in MODES]
                  for m in methods}
        fig = Figure(figsize=(10, 3.4))
        ax = fig.subplots()
        _bars(ax, groups, series, "one-step leg joint velocity error [rad/s]")
        fig.tight_layout()
        paths.append(out / "contact.png")
        fig.savefig(paths[-1], dpi=110)

    bodies = list(report[methods[0]]["open_loop"].get("per_body_pos_m_end", {}))
    if bodies:
        fig = Figure(figsize=(10, 3.4))
        ax = fig.subplots()
        _bars(ax, bodies, {m: [report[m]["open_loop"].get("per_body_pos_m_end", {}).get(b) for b in bodies]
                           for m in methods}, "open-loop body position error at the end [m]")
        fig.tight_layout()
        paths.append(out / "per_body.png")
        fig.savefig(paths[-1], dpi=110)
    return paths
