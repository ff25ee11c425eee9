"""Evaluation plots from summary rows (`transfer.report.summarize_rows`), one panel per body.

    summary = summarize_rows(rows, rng)
    plot_success_by_member(summary, out / "success_by_member.png")
    plot_speed_vs_height(summary, out / "speed_vs_height.png")        # needs height_cm
    plot_robustness(summary, out / "robustness.png", train_range=(0.6, 1.2))  # needs sweep_value

Each function returns True when it wrote the file and False, with a log line saying why,
when the rows lack what it needs (no per-member rows, no `height_cm`, no `sweep_value`).
Pooled rows (member "all") are never plotted: the plots are per member. A method keeps
its colour across all panels and plots of one call.

Figures are `matplotlib.figure.Figure` objects saved directly: no pyplot, no backend
switch, so importing this module leaves a notebook's inline backend alone.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from transfer.stats import wilson_interval

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ProgramMetric:
    """A DARPA Learning Locomotion metric: at least `speed_cm_s` over `height_cm` obstacles."""

    phase: str
    speed_cm_s: float
    height_cm: float


LEARNING_LOCOMOTION_METRICS = (
    ProgramMetric("Phase I", 1.2, 4.8),
    ProgramMetric("Phase II", 4.2, 7.8),
    ProgramMetric("Phase III", 7.2, 10.8),
)


def _colors(rows: list[dict]) -> dict[str, str]:
    methods = list(dict.fromkeys(r["method"] for r in rows))
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    return {m: cycle[i % len(cycle)] for i, m in enumerate(methods)}


def _by_robot(rows: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["robot"], []).append(r)
    return out


def _figure(n_panels: int, width: float, height: float):
    fig = Figure(figsize=(width, height * n_panels))
    axes = fig.subplots(n_panels, 1, squeeze=False)
    return fig, list(axes[:, 0])


def _save(fig: Figure, path: Path) -> bool:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    logger.info("wrote %s", path)
    return True


def plot_success_by_member(summary: list[dict], path: Path) -> bool:
    """Success rate per member (board) with Wilson error bars, bars grouped by method."""
    rows = [r for r in summary if not r["pooled"]]
    if not rows:
        logger.info("skipping %s: no per-member summary rows", path.name)
        return False
    colors = _colors(rows)
    bodies = _by_robot(rows)
    fig, axes = _figure(len(bodies), 8.0, 3.2)
    for ax, (robot, body) in zip(axes, bodies.items()):
        several = len({r["target"] for r in body}) > 1
        labels = list(dict.fromkeys(f"{r['target']}/{r['member']}" if several else r["member"] for r in body))
        methods = list(dict.fromkeys(r["method"] for r in body))
        width = 0.8 / len(methods)
        for j, method in enumerate(methods):
            mine = [r for r in body if r["method"] == method]
            x = [labels.index(f"{r['target']}/{r['member']}" if several else r["member"]) for r in mine]
            rate = np.array([r["success_rate"] for r in mine])
            ci = np.array([r["success_ci"] for r in mine]).reshape(-1, 2)
            ax.bar(np.array(x) + (j - (len(methods) - 1) / 2) * width, rate, width, color=colors[method],
                   yerr=[rate - ci[:, 0], ci[:, 1] - rate], capsize=2, label=method)
        ax.set_xticks(range(len(labels)), labels, rotation=20, ha="right", fontsize=8)
        ax.set_ylim(0, 1.25)  # headroom for the legend above bars at 100 %
        ax.set_yticks(np.linspace(0, 1, 6))
        ax.set_ylabel("success rate")
        ax.set_title(f"{robot}: success per member (95% Wilson)")
        ax.legend(fontsize=8, ncol=len(methods), loc="upper right")
    return _save(fig, path)


def plot_speed_vs_height(summary: list[dict], path: Path) -> bool:
    """Mean speed against obstacle height per method, a panel per robot and board class, the program metrics drawn in."""
    rows = [r for r in summary if not r["pooled"] and r.get("height_cm") is not None and r["speed_cm_s"] is not None]
    if not rows:
        logger.info("skipping %s: no per-member rows with height_cm and a speed", path.name)
        return False
    colors = _colors(rows)
    panels: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        panels.setdefault((r["robot"], str(r.get("board") or "all boards")), []).append(r)
    fig, axes = _figure(len(panels), 7.0, 3.0)
    metric_h = [m.height_cm for m in LEARNING_LOCOMOTION_METRICS]
    metric_v = [m.speed_cm_s for m in LEARNING_LOCOMOTION_METRICS]
    for ax, ((robot, board), body) in zip(axes, panels.items()):
        for method in dict.fromkeys(r["method"] for r in body):
            mine = sorted((r for r in body if r["method"] == method), key=lambda r: r["height_cm"])
            h = np.array([r["height_cm"] for r in mine], dtype=float)
            v = np.array([r["speed_cm_s"] for r in mine], dtype=float)
            ci = np.array([[np.nan if c is None else c for c in (r["speed_ci"] or (None, None))] for r in mine])
            err = np.nan_to_num(np.abs(np.stack([v - ci[:, 0], ci[:, 1] - v])))
            ax.errorbar(h, v, yerr=err, fmt="o", ms=4, capsize=2, color=colors[method], alpha=0.7)
            # several members may share a height: the line joins episode-weighted means
            heights = np.unique(h)
            n = np.array([r["episodes"] for r in mine], dtype=float)
            line = [np.average(v[h == x], weights=n[h == x]) for x in heights]
            ax.plot(heights, line, "-", color=colors[method], label=method)
        ax.plot(metric_h, metric_v, "k*:", ms=9, lw=1, label="Learning Locomotion metrics")
        for m in LEARNING_LOCOMOTION_METRICS:
            ax.annotate(f"{m.phase}\n{m.speed_cm_s:g} cm/s @ {m.height_cm:g} cm", (m.height_cm, m.speed_cm_s),
                        textcoords="offset points", xytext=(5, 5), fontsize=7)
        ax.set_xlabel("obstacle height [cm]")
        ax.set_ylabel("forward speed [cm/s]")
        ax.set_title(f"{robot}, {board}: speed against obstacle height (95% bootstrap)")
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_robustness(summary: list[dict], path: Path, train_range: tuple[float, float] | None = None,
                    param: str | None = None) -> bool:
    """Success against a swept Param per method, Wilson band, training range shaded.

    Members at the same `sweep_value` are merged (successes and episodes added). With
    `param=None` every `sweep_param` found gets its own panels (one per robot each).
    """
    rows = [r for r in summary if not r["pooled"] and r.get("sweep_value") is not None]
    if not rows:
        logger.info("skipping %s: no per-member rows with sweep_value", path.name)
        return False
    params = list(dict.fromkeys(r.get("sweep_param") for r in rows))
    if param is not None and param not in params:
        logger.info("skipping %s: no rows sweep %r (swept: %s)", path.name, param, params)
        return False
    colors = _colors(rows)
    panels = [(robot, p, body) for p in ([param] if param is not None else params)
              for robot, body in _by_robot([r for r in rows if r.get("sweep_param") == p]).items()]
    fig, axes = _figure(len(panels), 7.0, 3.2)
    for ax, (robot, swept, body) in zip(axes, panels):
        if train_range is not None:
            ax.axvspan(*train_range, color="0.85", label="training range")
        for method in dict.fromkeys(r["method"] for r in body):
            mine = [r for r in body if r["method"] == method]
            xs = sorted({float(r["sweep_value"]) for r in mine})
            s = [sum(r["successes"] for r in mine if float(r["sweep_value"]) == x) for x in xs]
            n = [sum(r["episodes"] for r in mine if float(r["sweep_value"]) == x) for x in xs]
            ci = np.array([wilson_interval(a, b) for a, b in zip(s, n)])
            ax.plot(xs, np.array(s) / np.array(n), "o-", color=colors[method], label=method)
            ax.fill_between(xs, ci[:, 0], ci[:, 1], color=colors[method], alpha=0.15, lw=0)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel(swept or "sweep value")
        ax.set_ylabel("success rate")
        ax.set_title(f"{robot}: robustness (95% Wilson band)")
        ax.legend(fontsize=8)
    return _save(fig, path)
