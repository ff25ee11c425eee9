"""The online estimator at work: traces, calibration, and latency after a parameter jump.

    trace = estimate_trace(sim, controller, student, duration_s=6.0, jumps={300: pset})
    corr = error_correlation(trace_dr, truth_dr, at_s=3.0)   # on training-DR episodes
    cal = calibration(trace, truth, at_s=3.0, support=1.0, coupling=coupling_signs(corr))
    lat = settling(trace, component=k, jump_s=3.0)   # time until the estimate settles

`estimate_trace` resets the Sim and steps it under an adaptive `PolicyController`
(with a history), reading the student's estimator (μ, σ of the privileged vector,
`StudentModel.estimate`) and latent ẑ from what the actor saw at every control step;
`jumps` applies ParameterSets mid-episode (`Sim.apply`, no reset), so the history
changes from one robot to another while the policy runs.

Calibration is checked per episode and Param: the estimate at `at_s` (an episode that
fell before is left out) against the true privileged vector; 95 % intervals that hold
the truth in about 95 % of episodes are calibrated, far fewer over-confident, all
of them for unidentifiable Params whose σ stays at the prior's width.

Settling: per environment, the estimate before the jump (mean over `window_s` before it)
and after (mean over the last `window_s`); the settling time is the first time after the
jump from which the estimate stays within `tolerance` of the step it made (20 %: within
a fifth of |after − before| of the final value). Jumps the estimator does not follow
(a step under `min_step` in normalized units) have no settling time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from transfer.episodes import run_episode, summarize
from transfer.parameter_set import ParameterSet

Z95 = 1.959964


@dataclass(frozen=True)
class EstimateTrace:
    """Per control step: time (T,), estimate mean/std (T, n, P), latent (T, n, L), alive (T, n)."""

    time_s: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    latent: np.ndarray
    alive: np.ndarray


def estimate_trace(sim, controller, student, duration_s: float,
                   jumps: dict[int, ParameterSet] | None = None) -> EstimateTrace:
    """Run controller on sim for duration_s, recording the student's estimates (module docstring)."""
    jumps = jumps or {}
    mean, std, latent = [], [], []

    def jump(k: int) -> None:
        if k in jumps:
            sim.apply(jumps[k])

    def read(k: int) -> None:
        with torch.inference_mode():
            z_hat, mu, log_std = student.adapt(controller.last_obs)
        mean.append(mu.numpy())
        std.append(log_std.exp().numpy())
        latent.append(z_hat.numpy())

    ep = run_episode(sim, controller, duration_s, before_step=jump, after_step=read)
    steps = len(ep.time_s)
    m = summarize(ep)
    fall_step = np.where(m["fell"], np.round(np.nan_to_num(m["time_to_fall_s"]) / sim.dt), steps + 1).astype(int)
    alive = np.arange(steps)[:, None] < fall_step[None, :]
    return EstimateTrace(ep.time_s, np.stack(mean), np.stack(std), np.stack(latent), alive)


def intervals(mean: np.ndarray, std: np.ndarray, support: float | None = 1.0,
              coupling: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The estimator's 95 % intervals: μ ± 1.96 σ, open past the training support they reach.

    The estimator only ever saw Params inside the training DR (|u| <= 1 in the privileged
    vector's units), so near an edge of that support it cannot tell "at the edge" from
    "beyond it": an interval that reaches an edge (μ + 1.96 σ >= 1) says "at least μ − 1.96 σ"
    and is open above, and likewise below. `support=None`: the plain Gaussian interval.

    coupling: (P, P) signs from `coupling_signs` (+1, −1 or 0). If Param k may lie beyond
    an edge, the estimator has explained data it never saw by moving the Params whose
    errors go with k's: a trunk 1.45 times heavier, past the 1.25 edge, comes out as the
    heaviest trunk it knows on weaker servos (kp and strength estimated low). So an interval
    open on one side of k also opens Param j's interval on the side the truth of j lies
    when k's truth is past that edge: above if their errors correlate positively and k is
    open above, and so on.
    """
    lo, hi = mean - Z95 * std, mean + Z95 * std
    if support is not None:
        lo = np.where(lo <= -support, -np.inf, lo)
        hi = np.where(hi >= support, np.inf, hi)
        if coupling is not None:
            up, down = np.isinf(hi).astype(float), np.isinf(lo).astype(float)
            pos, neg = (coupling > 0).astype(float), (coupling < 0).astype(float)
            # truth of k above mu_k: e_k = mu_k - u_k < 0, so e_j < 0 too where they correlate: u_j above mu_j
            open_hi = (up @ pos + down @ neg) > 0
            open_lo = (up @ neg + down @ pos) > 0
            hi = np.where(open_hi, np.inf, hi)
            lo = np.where(open_lo, -np.inf, lo)
    return lo, hi


COUPLED = 0.5
"""Error correlations at least this strong couple two Params' open intervals (`coupling_signs`)."""


def error_correlation(trace: EstimateTrace, truth: np.ndarray, at_s: float) -> np.ndarray:
    """(P, P) correlation of the standardized errors (μ − u)/σ at at_s over the live episodes."""
    k = min(int(np.searchsorted(trace.time_s, at_s)), len(trace.time_s) - 1)
    keep = trace.alive[k]
    mu, sd = trace.mean[k][keep], trace.std[k][keep]
    err = (mu - np.broadcast_to(truth, trace.mean[k].shape)[keep]) / sd
    if len(err) < 3:
        raise ValueError(f"error_correlation: {len(err)} live episodes; need at least 3")
    corr = np.corrcoef(err.T)
    return np.nan_to_num(corr)


def coupling_signs(corr: np.ndarray, threshold: float = COUPLED) -> np.ndarray:
    """(P, P) sign of each correlation at least `threshold` in magnitude, 0 elsewhere and on the diagonal."""
    signs = np.where(np.abs(corr) >= threshold, np.sign(corr), 0.0)
    np.fill_diagonal(signs, 0.0)
    return signs


def calibration(trace: EstimateTrace, truth: np.ndarray, at_s: float, labels: list[str],
                support: float | None = None, coupling: np.ndarray | None = None) -> dict:
    """Coverage of the 95 % intervals at at_s; truth (n, P) or (P,). Per Param and overall.

    `coverage` counts the estimator's intervals (`intervals`, open past the training
    support with `support=1.0`, coupled by `coupling`); for comparison `coverage_uncoupled`
    without the coupling and `coverage_gaussian` the plain μ ± 1.96 σ; `open_intervals` the
    share of intervals open on a side.
    """
    k = min(int(np.searchsorted(trace.time_s, at_s)), len(trace.time_s) - 1)
    keep = trace.alive[k]
    mu, sd = trace.mean[k][keep], trace.std[k][keep]
    truth = np.broadcast_to(truth, trace.mean[k].shape)[keep]
    lo, hi = intervals(mu, sd, support, coupling)
    inside = (truth >= lo) & (truth <= hi)
    gaussian = np.abs(truth - mu) <= Z95 * sd
    lo_e, hi_e = intervals(mu, sd, support)
    edges = (truth >= lo_e) & (truth <= hi_e)
    return {
        "episodes": int(keep.sum()), "at_s": float(trace.time_s[k]), "support": support,
        "coverage": float(inside.mean()) if inside.size else None,
        "coverage_gaussian": float(gaussian.mean()) if inside.size else None,
        "coverage_uncoupled": float(edges.mean()) if inside.size else None,
        "open_intervals": float(np.mean(~np.isfinite(lo) | ~np.isfinite(hi))) if inside.size else None,
        "per_param": {lab: {"coverage": float(inside[:, i].mean()), "coverage_gaussian": float(gaussian[:, i].mean()),
                            "rmse": float(np.sqrt(((truth[:, i] - mu[:, i]) ** 2).mean())),
                            "mean_std": float(sd[:, i].mean())} for i, lab in enumerate(labels)} if inside.size else {},
    }


def settling(series: np.ndarray, time_s: np.ndarray, jump_s: float, window_s: float = 0.5,
             tolerance: float = 0.2, min_step: float = 0.05) -> dict:
    """Settling of series (T, n) or (T, n, D) after a jump at jump_s (module docstring)."""
    x = series if series.ndim == 3 else series[..., None]
    dt = float(time_s[1] - time_s[0])
    j, w = int(np.searchsorted(time_s, jump_s)), max(1, int(round(window_s / dt)))
    before, after = x[max(0, j - w) : j].mean(0), x[-w:].mean(0)  # (n, D)
    step = np.linalg.norm(after - before, axis=-1)  # (n,)
    err = np.linalg.norm(x[j:] - after[None], axis=-1)  # (T - j, n)
    out = np.full(x.shape[1], np.nan)
    for e in np.flatnonzero(step >= min_step):
        outside = np.flatnonzero(err[:, e] > tolerance * step[e])
        out[e] = 0.0 if not len(outside) else (outside[-1] + 1) * dt
    settled = out[np.isfinite(out)]
    return {"step": float(np.mean(step)), "followed": int(len(settled)), "episodes": int(x.shape[1]),
            "settle_s_median": float(np.median(settled)) if len(settled) else None,
            "settle_s_p90": float(np.percentile(settled, 90)) if len(settled) else None}
