"""Reports of an estimate: the project's report.md/.html, and mujoco.sysid's on a few windows.

    write_summary(estimate, out, runtime_s, data_s)               # out/report.md, report.html, estimates.png
    path = sysid_report(problem, estimate, out / "sysid_report")   # .../report.html

`write_summary` is the estimate as `s2r sysid` prints it, one row per Param (estimate,
95 % interval, truth and error when the logs record it, nominal, prior range,
identifiable or why not), the fit's scalar statistics, where its time went (seconds
and window rollouts per phase of the trajectory fit), the regressor's base parameters
when it ran, and `estimates.png`: each Param's estimate and interval as a fraction of its
prior range, the truth and nominal marked. report.html is self-contained
(`transfer.html_report`); it links to mujoco.sysid's report when that was written.

`mujoco.sysid.default_report` plots every sequence it is given and the parameter table,
distribution and covariance; fed all the windows of a long log it writes pages of
plots, so it gets a handful (`windows`, spread over the logs) replayed from their
logged states, the nominal values as its "initial" and the estimate as its "fitted"
parameters (delays held at the estimate), and a Jacobian of those windows for its
covariance section. No videos (they need a renderer); that page loads plotly from the internet to draw.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from sysid.estimate import Estimate, ParamEstimate
from sysid.methods import delay
from sysid.methods.replay import Replay
from sysid.problem import SysidProblem
from transfer.html_report import Block, Heading, Image, Items, Paragraph, Table, write_documents

logger = logging.getLogger(__name__)
MUJOCO_REPORT = "sysid_report/report.html"
"""Where `s2r sysid` puts mujoco.sysid's report, relative to the run directory."""


def _g(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def _param_row(p: ParamEstimate) -> list[str]:
    value, ci = (_g(p.value), f"[{_g(p.ci[0])}, {_g(p.ci[1])}]") if p.identifiable else ("not identified", "-")
    err = "" if p.error_pct is None or not p.identifiable else f"{p.error_pct:.2f}%"
    flag = "yes" if p.identifiable else f"no: {p.note}"
    return [p.address, value, ci, _g(p.truth), err, _g(p.nominal), f"[{_g(p.prior[0])}, {_g(p.prior[1])}]",
            p.shared, flag]


def plot_estimates(estimate: Estimate, path: Path) -> bool:
    """Estimate, interval, truth and nominal of each Param with a finite prior, as fractions of that range."""
    params = [p for p in estimate.params.values() if all(map(math.isfinite, p.prior)) and p.prior[1] > p.prior[0]]
    if not params:
        logger.info("skipping %s: no Param with a finite prior range", path.name)
        return False
    fig = Figure(figsize=(7.0, 0.9 + 0.42 * len(params)))
    ax = fig.subplots()
    for y, p in enumerate(reversed(params)):
        lo, hi = p.prior

        def frac(v: float, lo=lo, hi=hi) -> float:
            return (v - lo) / (hi - lo)
        color = "tab:blue" if p.identifiable else "tab:gray"
        ax.plot([frac(p.ci[0]), frac(p.ci[1])], [y, y], "-", lw=3, color=color, alpha=0.6)
        ax.plot(frac(p.nominal), y, "|", ms=12, color="k", label="nominal" if y == 0 else None)
        if p.truth is not None:  # an open ring around the estimate's dot when they agree
            ax.plot(frac(p.truth), y, "o", ms=11, mfc="none", mew=1.5, color="tab:red",
                    label="truth" if y == 0 else None)
        ax.plot(frac(p.value), y, "o", ms=5, color=color, mfc=color if p.identifiable else "white",
                label="estimate, 95% interval" if y == 0 else None)
    ax.set_yticks(range(len(params)), [f"{p.address}  [{p.prior[0]:.3g}, {p.prior[1]:.3g}]" for p in reversed(params)],
                  fontsize=8)
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("position in the prior range (0: low end, 1: high end)")
    ax.set_title(f"{estimate.robot}: estimates (hollow: not identified)", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True


def summary_document(estimate: Estimate, runtime_s: float, data_s: float, plot: bool,
                     mujoco_report: bool) -> list[Block]:
    """The blocks of write_summary's report (module docstring)."""
    verdict = estimate.report.get("verdict") or ("misfit" if estimate.report.get("misfit") else "fit")
    doc: list[Block] = [
        Heading(1, f"s2r sysid: {estimate.robot}"),
        Paragraph(f"{len(estimate.params)} Param(s) from {data_s:.4g} s of logs in {runtime_s:.1f} s; "
                  f"method `{estimate.report.get('method', '-')}`; verdict: {verdict}. A Param the logs do not "
                  "determine is shown as not identified, never as a number."),
        Heading(2, "Params"),
        Table(["Param", "estimate", "95% interval", "truth", "error", "nominal", "prior", "shared", "identifiable"],
              [_param_row(p) for p in estimate.params.values()]),
    ]
    if plot:
        doc.append(Image("estimates.png", alt="estimates.png"))
    stats = {k: v for k, v in estimate.report.items() if isinstance(v, int | float | str) and k != "verdict"}
    if stats:
        doc += [Heading(2, "Fit"), Table(["statistic", "value"],
                                         [[k, _g(v) if isinstance(v, float) else str(v)] for k, v in stats.items()])]
    seconds, rollouts = estimate.report.get("seconds") or {}, estimate.report.get("rollouts") or {}
    if seconds:
        doc += [Heading(2, "Where the time goes"),
                Table(["phase", "seconds", "window rollouts"],
                      [[k, f"{v:.1f}", str(rollouts.get(k, "-"))] for k, v in seconds.items()])]
    regressor = estimate.report.get("regressor") or {}
    if regressor.get("base_parameters"):
        doc.append(Heading(2, "Regressor: base parameters"))
        if regressor.get("warning"):
            doc.append(Paragraph(f"Warning: {regressor['warning']}"))
        doc.append(Table(["expression", "estimate", "95% interval"],
                         [[b["expression"], _g(b["estimate"]), f"[{_g(b['ci'][0])}, {_g(b['ci'][1])}]"]
                          for b in regressor["base_parameters"]]))
    if mujoco_report:
        doc.append(Items([f"mujoco.sysid's report on a few windows (it loads plotly from the internet): "
                          f"[{MUJOCO_REPORT}]({MUJOCO_REPORT})"]))
    return doc


def write_summary(estimate: Estimate, folder: Path, runtime_s: float, data_s: float) -> tuple[Path, Path]:
    """Write folder/report.md, report.html and estimates.png; returns the md and html paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plot = plot_estimates(estimate, folder / "estimates.png")
    doc = summary_document(estimate, runtime_s, data_s, plot, (folder / MUJOCO_REPORT).is_file())
    return write_documents(doc, folder)


def sysid_report(problem: SysidProblem, estimate: Estimate, folder: Path, windows: int = 4) -> Path:
    """Write folder/report.html; returns its path."""
    import scipy.optimize
    from mujoco import minimize

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    pick = np.unique(np.linspace(0, len(problem.windows) - 1, min(windows, len(problem.windows))).round().astype(int))
    small = dataclasses.replace(problem, windows=tuple(problem.windows[i] for i in pick))
    replay = Replay(small, nthread=1)
    found = {a: p.value for a, p in estimate.params.items()}
    start = {fp.address: fp.start for fp in problem.params}
    numbers = {a: found.get(a, start[a]) for a in start}
    free = [a for a in start if not delay.is_delay(a)]
    # the report compares Params at the estimate's delays
    start.update({a: numbers[a] for a in start if delay.is_delay(a)})
    initial, fitted = replay.parameters(start, free), replay.parameters(numbers, free)
    x = fitted.as_vector()
    lower, upper = fitted.get_bounds()
    r = replay.residual(fitted)
    jac, _ = minimize.jacobian_fd(
        residual=lambda xs: replay.residual(fitted, xs), x=x[:, None], r=r[:, None],
        eps=np.float64(1e-6), n_res=0, bounds=[lower[:, None], upper[:, None]],
    )
    result = scipy.optimize.OptimizeResult(x=x, jac=jac, grad=jac.T @ r)
    replay.mjs.default_report(
        models_sequences=replay.sequences, initial_params=initial, opt_params=fitted,
        residual_fn=replay.residual_fn, opt_result=result, title=f"s2r sysid: {problem.graph.name}",
        save_path=folder, build_model=replay.build_model, generate_videos=False,
    )
    return folder / "report.html"
