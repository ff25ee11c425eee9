"""Trajectory matching: the Params whose window replays best match the logs.

    estimate = fit_trajectory(problem, rng, max_iters=30, nthread=2)
    estimate.params["actuator/.*/kp"].value, .ci, .identifiable

The residual is `sysid.methods.replay`: every window replayed from its logged state
under the candidate Params, minus the logged qpos/qvel, over the sensor noise, with the
window's initial-state error marginalized out (`sysid.methods.shooting`). Each fit is
mujoco.sysid's `optimize` with the "mujoco" backend (`mujoco.minimize.least_squares`:
Levenberg-Marquardt in box bounds, finite-difference Jacobians whose candidates roll out
together; it stops once a step gains less than `STALL`), inside the prior ranges. In rounds:

0. from the nominal values (or `start`), on `COARSE_WINDOWS` windows: the logged
   states are held (their errors only projected out) and delays are continuous (the
   control history read with linear interpolation, a smooth stand-in for MuJoCo's
   zero-order hold), so that delays, gains and inertia are fitted together: a delay
   searched alone, at wrong gains, lands steps away and drags the rest with it;
1. on every window: each window's state takes damped Gauss-Newton steps towards the
   data (its prior the logged state; `sysid.methods.shooting`), delays snap to whole
   physics steps (a search of the steps around the continuous value, the other Params
   profiled out linearly: `sysid.methods.delay`), the other Params refit: LM, then up to
   `GN_STEPS` Gauss-Newton steps on central secants with a line search, which take the
   Params down the narrow valleys where LM's regularized steps stall;
2. the same again (the states re-linearized at the better values; the delays searched
   `HELD_STEPS` either side once a round has left them where they were), until a round
   moves no Param by more than half its interval (`CONVERGED`) while the states' step no
   longer lowers the residual (`SETTLED`), at most `rounds`.

Why each piece is there (LittleDog standing, 0.1 rad multisine, docs/results.md has the
figures): without the state marginalization, damping and armature come out biased by a
factor of two; a delay searched alone at nominal gains biases the rest by tens of
percent; an undamped state step can jump to a basin where a contact makes or breaks and
pull the Params several intervals off. The objective stays rough at the intervals' scale
(contact onsets and stick-slip a physics step earlier or later), with flat valleys where
the optimizer stops anywhere: hence the profile intervals below.

Before fitting, every Param is perturbed across its range on a few windows: one that
changes no replayed signal at all (a foot's friction on a robot that touches nothing)
cannot be informed by these logs, which is a UserError, not a flag. Intervals and flags:
`sysid.identifiability`, from the Jacobian at the optimum, then each interval widened to
the Param's profile-likelihood interval (`sysid.methods.profile`: the other Params
refitted, where the cost rises by chi2(1)), which follows the curved, rough valleys the
Jacobian's curvature does not see; the estimate moves to the lowest point the profiles
reach, and a Param whose profile interval is wide or open is flagged. They describe the
noise, so a fit that cannot replay the logs to about the noise (rms > `MISFIT`) is a
misfit: its verdict says so and no Param of it counts as identified.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import logging
import time
from collections.abc import Mapping

import numpy as np

from robots.errors import UserError
from sysid.backend import mujoco_sysid
from sysid.estimate import Estimate, ParamEstimate
from sysid.identifiability import assess
from sysid.methods import delay, profile, shooting
from sysid.methods.batch import rolled_out
from sysid.methods.replay import Replay, quiet_absl
from sysid.problem import SysidProblem
from transfer.sim import usable_cores

log = logging.getLogger(__name__)
COARSE_WINDOWS = 16
"""Round 0 (from the nominal values, the longest) fits on this many windows only."""
MISFIT = 1.3
"""A fit whose residual rms exceeds this many noise stds is misspecified: the model cannot
reproduce the logs, so its estimates absorb what it lacks and none counts as identified."""
CONVERGED = 0.5
"""Rounds stop once one moves no Param by more than this fraction of its 95 % interval ..."""
SETTLED = 0.01
"""... and the window states' step no longer lowers the residual by this fraction: the
Params can sit still for a round or two while the states are still settling (LM stalls
where the Params trade off) and then move again, several intervals on LittleDog."""
SEARCH_STEPS = 4
"""After the joint fit with continuous delays, whole steps are searched this far either side ..."""
HELD_STEPS = 1
"""... and this far in a round after one that left every delay where it was (the final
search, for the delays' intervals, goes `SEARCH_STEPS` again)."""
GN_STEPS = 4
"""Gauss-Newton steps after each round's Levenberg-Marquardt fit (`_gauss_newton`) ..."""
GN_GAIN = 1e-5
"""... while one lowers |r|^2 by at least this fraction of it. LM's regularized steps stall in
the Params' valleys (four rounds at damping -6.4 % in the acceptance run, then a jump to
-1.1 %; without these steps the seed-7 log's fit still moved 5 intervals at the round
limit). Gauss-Newton alone, without LM first, stalls too (damping 9 % off)."""
LM_OPTIONS = {"x_scale": "jac", "mu_min": 1e-4, "mu_max": 1e5, "mu_factor": 10.0, "xtol": 1e-6}
"""mujoco.minimize.least_squares settings. Column-scaled steps ("jac"), so the scaled
Hessian has a unit diagonal: its default regularizer ladder (1e-6 to 1e8 by 10^0.1)
spends ~140 residual evaluations failing to improve at the optimum, this one (by 10x)
at most 9. Near the optimum the Params trade off along narrow valleys (viscous damping
against armature and kp, dry friction against damping), where Levenberg-Marquardt's
steps get short before they get small: the earlier settings (mu_max 1e2, xtol 1e-3)
stopped LittleDog's fit there, with damping 7-15 % off and intervals that missed the
truth, on clean logs as on noisy ones; these (with up to 8 rounds) bring all seven within 1 % (60 s, 48 windows)."""


STALL = 0.05
"""A Levenberg-Marquardt fit stops at the first accepted step that lowers |r|^2 by less than this
many noise variances: 1.3 % of the rise (3.84) that bounds a 95 % profile interval, which
the estimate's last moves are then left to. Near the optimum LM's steps crawl on the
cost's rough floor (the acceptance run's last round: 13 steps of 0.003-0.03 noise
variances each, its regularizer at 1e2-1e3, a fifth of the run's rollouts)."""


def fit_trajectory(
    problem: SysidProblem,
    rng: np.random.Generator,
    max_iters: int = 30,
    nthread: int | None = None,
    rel_ci: float = 0.05,
    start: Mapping[str, float] | None = None,
    rounds: int = 8,
) -> Estimate:
    """Sysid method: fit every Param of the problem by trajectory matching.

    Args:
        problem: the checked problem (`sysid.problem.build_problem`).
        rng: picks the windows of the informativeness probe.
        max_iters: Levenberg-Marquardt iterations per fit.
        nthread: rollout threads (default: all cores).
        rel_ci: identifiable if the 95 % half-width is below this fraction of the value.
        start: starting numbers by address (default: nominal).
        rounds: at most this many rounds (0 and at least 1; see the module docstring).

    Raises:
        UserError: a Param no replayed signal depends on.
    """
    t0 = time.perf_counter()
    clock = _Clock()
    nthread = nthread or usable_cores()
    numbers = {fp.address: fp.start for fp in problem.params} | dict(start or {})
    smooth = [fp.address for fp in problem.params if not delay.is_delay(fp.param.attr)]
    delays = [a for a in numbers if delay.is_delay(a)]
    with clock("probe"):
        check_informative(problem, numbers, rng, nthread)
    report: dict = {"method": "trajectory", "windows": len(problem.windows), "iterations": 0, "rounds": []}
    # round 0, on a few windows: logged states held (projected only), delays continuous
    # (linear interpolation of the control history), everything fitted jointly
    with clock("round 0"):
        coarse = Replay(_spread(problem, COARSE_WINDOWS), nthread)
        coarse.smooth_delay = bool(delays)
        report["rms_start"] = _rms(coarse.residual(coarse.parameters(numbers, [])))
        states = shooting.recentre(coarse, numbers, move=False)
        numbers, report["iterations"], _ = _least_squares(coarse, numbers, list(numbers), max_iters)
        report["rounds"].append({**states, "windows": len(coarse.windows), "numbers": dict(numbers)})
    log.info("round 0 (%d windows, continuous delays): rms %.3g -> %.3g noise std, %.0f s", len(coarse.windows),
             report["rms_start"], _rms(coarse.residual(coarse.parameters(numbers, []))), time.perf_counter() - t0)
    # then every window: states move, delays snap to whole steps, the rest refits
    replay = Replay(problem, nthread)
    profiles: dict = {}
    rms_last = np.inf
    stable = False
    for round_ in range(1, max(rounds, 2)):
        before = dict(numbers)
        with clock(f"round {round_} states"):
            states = shooting.recentre(replay, numbers, move=True)
        with clock(f"round {round_} delays"):
            if delays:
                numbers, profiles = delay.search(replay, numbers, smooth, around=HELD_STEPS if stable else SEARCH_STEPS)
        moved = 0.0
        with clock(f"round {round_} fit"):
            if smooth:
                numbers, iters, half = _least_squares(replay, numbers, smooth, max_iters)
                numbers, gn = _gauss_newton(replay, numbers, smooth)
                report["iterations"] += iters + gn
                # how far the round moved each Param, in units of its (Gauss-Newton) interval
                moved = max(abs(numbers[a] - before[a]) / max(h, 1e-300) for a, h in half.items())
        stable = all(numbers[a] == before[a] for a in delays)
        report["rounds"].append({**states, "windows": len(replay.windows), "moved_ci": moved,
                                 "numbers": dict(numbers)})
        log.info("round %d/%d (%d windows): rms %.3g noise std before it, Params moved %.2g intervals, %.0f s",
                 round_, max(rounds, 2) - 1, len(replay.windows), states["rms_before"], moved, time.perf_counter() - t0)
        settled = states["rms_before"] > (1.0 - SETTLED) * rms_last
        rms_last = states["rms_before"]
        if stable and moved < CONVERGED and settled:
            break
    with clock("intervals"):
        # the states' projection linearized at the final values (the last round's is at the
        # values before its fit), so the intervals and profiles see the final model
        shooting.recentre(replay, numbers, move=False)
        if delays:  # the profiles at the final values
            numbers, profiles = delay.search(replay, numbers, smooth, around=SEARCH_STEPS)
        params: dict[str, ParamEstimate] = {}
        if smooth:
            smooth_params, report["profile"] = _smooth_estimates(problem, replay, numbers, smooth, rel_ci)
            params.update(smooth_params)
            numbers.update({a: pe.value for a, pe in smooth_params.items()})
        r = replay.residual(replay.parameters(numbers, []))
        for address, prof in profiles.items():
            params[address] = delay.delay_estimate(problem, address, prof, "trajectory")
    report.update(rms_end=_rms(r), residual_rows=len(r), runtime_s=time.perf_counter() - t0,
                  data_s=problem.duration_s, seconds=clock.seconds,
                  rollouts=clock.rollouts)
    report["misfit"] = bool(report["rms_end"] > MISFIT)
    if report["misfit"]:
        why = (f"misfit: the fitted model replays the logs to {report['rms_end']:.2f} noise std, not ~1 "
               f"(> {MISFIT:g}); something the fitted Params cannot express differs (other Params, "
               f"unmodelled effects), so the values are biased and the intervals cover only the noise")
        log.warning(why)
        report["verdict"] = why
        params = {a: dataclasses.replace(p, identifiable=False, note=f"{why}; fit the other Params too"
                                         if not p.note else f"{p.note}; {why}") for a, p in params.items()}
    return Estimate(problem.graph.name, params, report)


def _spread(problem: SysidProblem, count: int) -> SysidProblem:
    """The problem with at most count of its windows, spread evenly."""
    if len(problem.windows) <= count:
        return problem
    pick = np.unique(np.linspace(0, len(problem.windows) - 1, count).round().astype(int))
    return dataclasses.replace(problem, windows=tuple(problem.windows[i] for i in pick))


class _Clock:
    """Seconds and window rollouts (trajectories) spent per named phase, for the report."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.rollouts: dict[str, int] = {}

    @contextlib.contextmanager
    def __call__(self, name: str):
        t, n = time.perf_counter(), rolled_out()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t
            self.rollouts[name] = self.rollouts.get(name, 0) + rolled_out() - n


def _least_squares(replay: Replay, numbers: dict[str, float], free: list[str], max_iters: int):
    """(numbers, iterations, {address: Gauss-Newton 95 % half-width [its units]}) of one fit.

    The fit ends where mujoco.minimize ends it, or at the first accepted step that lowers
    |r|^2 by less than `STALL` (`_Stalled`), at the point before that step.
    """
    mjs = replay.mjs
    pdict = replay.parameters(numbers, free).move_off_bounds()
    trace = io.StringIO()
    try:
        with quiet_absl():
            opt, result = mjs.optimize(pdict, replay.residual_fn, optimizer="mujoco", verbose=False,
                                       max_iters=max_iters, jacobian=lambda x, r: replay.jacobian(pdict, x),
                                       output=trace, iter_callback=_stop_when_stalled, **LM_OPTIONS)
        # the backend's last Jacobian is at the end point (its full-verbosity trace), and
        # its objective is |r|^2 / 2 there
        jac, objective, end = np.asarray(result.jac), float(result.extras["objective"][-1]), replay.numbers(opt)
    except _Stalled as stop:
        pdict.update_from_vector(np.asarray(stop.entry.candidate).reshape(-1))
        jac, objective, end = np.asarray(stop.entry.jacobian), float(stop.entry.objective), replay.numbers(pdict)
        trace.write(f"Stopped: a step lowered |r|^2 by {2 * float(stop.entry.reduction):.2g} < {STALL:g}\n")
    lines = [ln for ln in trace.getvalue().splitlines() if ln.strip()]
    log.debug("least squares:\n%s", "\n".join(lines))
    iters = sum(1 for ln in lines if ln.startswith("iter:"))
    sigma2 = 2.0 * objective / max(jac.shape[0] - jac.shape[1], 1)
    var = sigma2 * np.diag(np.linalg.pinv(jac.T @ jac))
    half = {a: 1.96 * float(np.sqrt(max(v, 0.0))) * replay.problem.param(a).scale for a, v in zip(free, var)}
    return end, iters, half


class _Stalled(Exception):
    """Ends a Levenberg-Marquardt fit from inside mujoco.minimize's loop (it has no such rule of its own)."""

    def __init__(self, entry) -> None:
        super().__init__("stalled")
        self.entry = entry
        """The iteration's log: its point (before the step), objective and Jacobian there."""


def _stop_when_stalled(trace: list) -> None:
    """mujoco.minimize iter_callback: raise `_Stalled` after an accepted step below `STALL`.

    Its logs' reduction is of |r|^2 / 2; the log after the loop (the end point) has none.
    """
    reduction = float(trace[-1].reduction)
    if 0.0 < reduction < STALL / 2:
        raise _Stalled(trace[-1])


def _gauss_newton(replay: Replay, numbers: dict[str, float], free: list[str],
                  steps: int = GN_STEPS) -> tuple[dict[str, float], int]:
    """(numbers, steps taken) of Gauss-Newton on central secants.

    Each step solves the column-scaled linear least squares for the full step, clipped to
    the box, tries it at full, half, quarter, eighth and sixteenth length in one batch of
    rollouts and keeps the best; it stops at the first step that lowers |r|^2 by less than
    GN_GAIN of it.
    """
    pdict = replay.parameters(numbers, free)
    lower, upper = pdict.get_bounds()
    x = pdict.as_vector()
    r = replay.residual(pdict, x[:, None])[:, 0]
    cost, taken = float(r @ r), 0
    for _ in range(steps):
        jac = replay.jacobian(pdict, x)
        norms = np.linalg.norm(jac, axis=0)
        norms[norms == 0] = 1.0
        step = -np.linalg.lstsq(jac / norms, r, rcond=1e-10)[0] / norms
        trials = np.stack([np.clip(x + step / 2**k, lower, upper) for k in range(5)], axis=1)
        res = replay.residual(pdict, trials)
        costs = np.einsum("nk,nk->k", res, res)
        best = int(np.argmin(costs))
        if costs[best] >= (1.0 - GN_GAIN) * cost:
            break
        x, r, cost, taken = trials[:, best], res[:, best], float(costs[best]), taken + 1
    pdict.update_from_vector(x)
    log.debug("Gauss-Newton: %d steps, |r|^2 %.6g", taken, cost)
    return replay.numbers(pdict), taken


def _smooth_estimates(problem: SysidProblem, replay: Replay, numbers: dict[str, float],
                      free: list[str], rel_ci: float) -> tuple[dict[str, ParamEstimate], dict]:
    """Estimates of the smooth Params: Wald flags and half-widths, widened to the profile intervals.

    The estimate moves to the lowest point the profiles found (the optimizer stops on the
    cost's rough floor; `sysid.methods.profile`). Returns the estimates and a report.
    """
    pdict = replay.parameters(numbers, free)
    x = pdict.as_vector()
    lower, upper = pdict.get_bounds()
    r = replay.residual(pdict, x[:, None])[:, 0]
    jac = replay.jacobian(pdict, x)
    lengths = [w.rows * 2 * problem.model.nv + (0 if b is None else b.shape[1]) for w, b in zip(replay.windows, replay.basis)]
    clusters = np.repeat(np.arange(len(lengths)), lengths)
    nuisance = sum(0 if b is None else b.shape[1] for b in replay.basis)
    verdicts = assess(jac, r, x, lower, upper, free, np.ones(len(free)), clusters, rel_ci,
                      mujoco_sysid().calculate_intervals, nuisance)
    s2 = float(r @ r) / max(len(r) - len(free) - nuisance, 1)
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    wald = 1.96 * np.sqrt(np.maximum(np.diag(cov), 0.0))
    half = np.array([v.half_width for v in verdicts])
    inflate = np.where(wald > 0, (np.where(np.isfinite(half), half, wald) / np.maximum(wald, 1e-300)) ** 2, 1.0)
    t0 = time.perf_counter()
    prof = profile.profile(replay, pdict, x, jac, r, cov, s2, inflate)
    moved = not np.array_equal(prof.best_x, x)
    report = {"profile_s": time.perf_counter() - t0, "profile_cost_drop": float(r @ r) / s2 - prof.best_cost,
              "profile_moved": {a: float((b - xi) * problem.param(a).scale) for a, b, xi in zip(free, prof.best_x, x)}}
    log.info("profile intervals in %.0f s%s", report["profile_s"],
             f"; a lower point {report['profile_cost_drop']:.2g} noise variances down, the estimate moves there"
             if moved else "")
    out = {}
    for i, (address, v) in enumerate(zip(free, verdicts)):
        fp = problem.param(address)
        xi = prof.best_x[i]
        value = float(xi * fp.scale)
        lo_x = min(prof.lower[i], xi - half[i]) if np.isfinite(half[i]) else -np.inf
        hi_x = max(prof.upper[i], xi + half[i]) if np.isfinite(half[i]) else np.inf
        ci = (max(lo_x * fp.scale, fp.lower), min(hi_x * fp.scale, fp.upper))
        identifiable, note = v.identifiable, v.note
        ref = max(abs(xi), 0.1) * fp.scale
        reach = max(value - ci[0], ci[1] - value)
        if identifiable and not (np.isfinite(lo_x) and np.isfinite(hi_x)):
            identifiable, note = False, "profile interval open: the cost never rises enough within its prior range"
        elif identifiable and reach > rel_ci * ref:
            identifiable, note = False, f"95% profile interval reaches {100 * reach / ref:.3g}% from its value"
        out[address] = ParamEstimate(
            address=address, value=value, ci=(float(ci[0]), float(ci[1])), identifiable=identifiable,
            shared=fp.shared, nominal=fp.nominal_value, prior=(fp.lower, fp.upper), elements=fp.param.names,
            method="trajectory", truth=problem.truth(address), note=note,
        )
    return out, report


def check_informative(problem: SysidProblem, numbers: Mapping[str, float], rng: np.random.Generator,
                      nthread: int, probe_windows: int = 6) -> None:
    """UserError for a Param whose every value in its range replays the same signals."""
    picks = rng.choice(len(problem.windows), size=min(probe_windows, len(problem.windows)), replace=False)
    sub = dataclasses.replace(problem, windows=tuple(problem.windows[i] for i in sorted(picks)))
    replay = Replay(sub, nthread)
    for fp in problem.params:
        pdict = replay.parameters(numbers, free=[fp.address])
        probe = np.array([[fp.lower, 0.5 * (fp.lower + fp.upper), fp.upper]]) / fp.scale
        r = replay.residual(pdict, probe)
        if np.all(r == r[:, :1]):
            raise UserError(
                f"Param {fp.address!r} cannot be informed by these logs: across its range "
                f"[{fp.lower:g}, {fp.upper:g}] it changes no logged signal "
                f"({_why(problem, fp)}); drop it from params"
            )


def _why(problem: SysidProblem, fp) -> str:
    if fp.param.kind in ("geom", "terrain"):
        return "the geoms it names never touch anything in these logs" if problem.fixed_base else \
            "the geoms it names never make a contact that depends on it"
    return "nothing in these logs depends on it"


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(r**2))) if r.size else 0.0
