"""Actuator delay: a profile over whole physics steps, to within one step.

    est = estimate_delay(problem, rng)              # only the delay Params; others nominal
    steps, ssr = profile(replay, numbers, "actuator/.*/delay")

MuJoCo's actuator delay reads the control history with a zero-order hold, so every
delay in ((k - 1) dt, k dt] acts as exactly k physics steps (dt = timestep), and the
residual is a staircase in the delay: no gradient for a least-squares solver. So the
delay is found by evaluating the window residual at k = 0 .. K steps (K: the history
buffer), all candidates of all windows in one batch of rollouts, the other Params held at
their current values; the model is given (k - 1/2) dt, which is k steps without
rounding ambiguity. The estimate is k* dt.

Interval: the candidates whose residual is within the 95 % likelihood-ratio threshold
of the best, SSR - SSR* <= 3.84 sigma^2, sigma^2 = SSR* / (N - p), widened to the delays
that act like them: ((k - 1) dt, k dt] for a whole step, k dt +- dt/2 for an edge. Identifiable when that spans at most
two steps and k* is not the last step the buffer holds. Several delay addresses (per
leg, say) are found one at a time, twice round.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from sysid.estimate import Estimate, ParamEstimate
from sysid.methods.replay import Replay
from sysid.problem import SysidProblem
from transfer.sim import usable_cores

CHI2_95 = 3.841


def is_delay(address_or_attr: str) -> bool:
    return address_or_attr.rsplit("/", 1)[-1] == "delay"


def model_delay(steps: int, dt: float) -> float:
    """The actuator_delay [s] that acts as `steps` physics steps, away from the rounding edge."""
    return 0.0 if steps <= 0 else (steps - 0.5) * dt


def steps_of(delay_s: float, dt: float) -> int:
    """Physics steps a delay acts as: ceil(delay / dt)."""
    return int(np.ceil(delay_s / dt - 1e-6))


def profile(replay: Replay, numbers: dict[str, float], address: str,
            jac: np.ndarray | None = None, around: int | None = None) -> dict[str, np.ndarray]:
    """The residual over candidate delays of one address, the others at numbers.

    Candidates: (k - 1/2) dt for k = 0 .. K (whole steps, clear of the rounding edge; with
    `around`, only k within that many steps of the current delay),
    then the two edges k dt and (k - 1) dt around the best, which a simulator's log
    with a delay of exactly k steps needs (there float rounding decides, row by row,
    between k and k + 1 steps, and only the same float reproduces it).

    With jac (N, p), the Jacobian of the residual in the other Params, each SSR is the
    one left after the best linear change of those Params: a delay is partly a matter
    of gains and inertia, and this keeps the search from choosing one that only fits
    the wrong values the others have now.

    Returns:
        {"delay": model delays [s], "steps": steps they act as, "ssr": (n,), "rows": N}.
    """
    fp = replay.problem.param(address)
    dt = replay.problem.model.opt.timestep
    steps = np.arange(int(round(fp.upper / dt)) + 1)
    if around is not None:
        now = steps_of(numbers[address], dt)
        steps = steps[np.abs(steps - now) <= around]
    coarse = np.array([model_delay(int(k), dt) for k in steps])
    basis = np.linalg.qr(jac)[0] if jac is not None and jac.size else None
    ssr, rows = _ssr(replay, numbers, address, coarse, basis)
    k = int(steps[np.argmin(ssr)])
    edges = np.array([e for e in (k * dt, (k - 1) * dt) if 0 < e <= fp.upper + 1e-12])
    delays = np.concatenate([coarse, edges])
    if len(edges):
        ssr = np.concatenate([ssr, _ssr(replay, numbers, address, edges, basis)[0]])
    return {"delay": delays, "steps": np.array([steps_of(d, dt) for d in delays]), "ssr": ssr, "rows": np.array(rows)}


def _ssr(replay: Replay, numbers: dict[str, float], address: str, delays: np.ndarray,
         basis: np.ndarray | None) -> tuple[np.ndarray, int]:
    """(SSR of each delay, residual rows), with the span of basis (orthonormal, N x p) projected out."""
    fp = replay.problem.param(address)
    pdict = replay.parameters(numbers, free=[address])
    r = replay.residual(pdict, delays[None, :] / fp.scale)
    if basis is not None:
        r = r - basis @ (basis.T @ r)
    return np.sum(r**2, axis=0), r.shape[0]


def search(replay: Replay, numbers: dict[str, float], smooth: list[str],
           around: int | None = None) -> tuple[dict[str, float], dict[str, dict]]:
    """Best step for every delay address, one at a time (twice round if several).

    The other (smooth) Params are profiled out linearly (`profile`); `around` limits
    the candidates to that many steps either side of the current delays.
    """
    numbers = dict(numbers)
    addresses = [fp.address for fp in replay.problem.params if is_delay(fp.param.attr)]
    profiles: dict[str, dict] = {}
    for _ in range(2 if len(addresses) > 1 else 1):
        for address in addresses:
            jac = replay.jacobian(replay.parameters(numbers, smooth)) if smooth else None
            prof = profile(replay, numbers, address, jac, around)
            numbers[address] = float(prof["delay"][np.argmin(prof["ssr"])])
            prof["dof"] = np.array(max(int(prof["rows"]) - len(smooth) - len(addresses), 1))
            profiles[address] = prof
    return numbers, profiles


def delay_estimate(problem: SysidProblem, address: str, prof: dict, method: str) -> ParamEstimate:
    """ParamEstimate of one delay address from its profile (module docstring)."""
    fp = problem.param(address)
    dt = problem.model.opt.timestep
    steps, ssr, delays = prof["steps"], prof["ssr"], prof["delay"]
    best = int(np.argmin(ssr))
    sigma2 = ssr[best] / prof["dof"]
    inside = ssr - ssr[best] <= CHI2_95 * sigma2
    # a whole-step candidate stands for every delay acting as its steps, ((k-1) dt, k dt];
    # an edge k dt (a log that mixes k and k+1 steps) for k dt +- dt/2
    edge = np.isclose(delays, steps * dt) & (delays > 0)
    lows = np.where(edge, delays - dt / 2, np.maximum(steps - 1, 0) * dt)
    highs = np.where(edge, delays + dt / 2, steps * dt)
    ci = (float(lows[inside].min()), float(highs[inside].max()))
    lo, hi = int(steps[inside].min()), int(steps[inside].max())
    flat = np.ptp(ssr) <= CHI2_95 * sigma2
    note = ""
    if flat:
        note = "no logged signal depends on it" if np.ptp(ssr) == 0 else "the residual hardly changes with it"
    elif hi - lo > 1:
        note = f"95% interval spans {hi - lo + 1} physics steps"
    elif steps[best] == int(round(fp.upper / dt)):
        note = "at the end of the actuators' control history (max_delay_s in robot.yaml)"
    return ParamEstimate(
        address=address, value=float(steps[best] * dt), ci=ci,
        identifiable=not note, shared=fp.shared, nominal=fp.nominal_value, prior=(fp.lower, fp.upper),
        elements=fp.param.names, method=method, truth=problem.truth(address),
        note=note or f"{steps[best]} physics steps of {dt * 1e3:g} ms",
    )


def estimate_delay(problem: SysidProblem, rng: np.random.Generator, nthread: int | None = None) -> Estimate:
    """Sysid method: every delay Param by its step profile; the other Params stay nominal."""
    t0 = time.perf_counter()
    delays = [fp for fp in problem.params if is_delay(fp.param.attr)]
    if not delays:
        from robots.errors import UserError

        raise UserError("method=delay needs an actuator delay Param, e.g. params=[actuator/.*/delay]")
    sub = dataclasses.replace(problem, params=tuple(delays))
    replay = Replay(sub, nthread or usable_cores())
    numbers = {fp.address: fp.start for fp in delays}
    numbers, profiles = search(replay, numbers, smooth=[])
    params = {a: delay_estimate(sub, a, prof, "delay") for a, prof in profiles.items()}
    report = {"delay": {a: {k: prof[k] for k in ("delay", "ssr")} for a, prof in profiles.items()},
              "runtime_s": time.perf_counter() - t0}
    return Estimate(problem.graph.name, params, report)
