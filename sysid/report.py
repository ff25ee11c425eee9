"""mujoco.sysid's HTML report for an estimate, on a few of the problem's windows.

    path = sysid_report(problem, estimate, out / "sysid_report")   # .../report.html

`mujoco.sysid.default_report` plots every sequence it is given and the parameter table,
distribution and covariance; fed all the windows of a long log it writes pages of
plots, so it gets a handful (`windows`, spread over the logs) replayed from their
logged states, the nominal values as its "initial" and the estimate as its "fitted"
parameters (delays held at the estimate), and a Jacobian of those windows for its
covariance section. No videos (they need a renderer).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from sysid.estimate import Estimate
from sysid.methods import delay
from sysid.methods.replay import Replay
from sysid.problem import SysidProblem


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
