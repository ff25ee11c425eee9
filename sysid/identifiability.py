"""Intervals and identifiability flags from the Jacobian at a least-squares optimum.

    verdicts = assess(J, r, x, lower, upper, names, rel_ci=0.05)
    verdicts[i].half_width, .identifiable, .note

Intervals: mujoco.sysid's `calculate_intervals` (Gauss-Newton covariance
sigma^2 (J^T J)^-1, sigma^2 = |r|^2 / (N - p), Student-t 95 %, infinite along directions
of J^T J that are numerically zero), with sigma^2's degrees of freedom less the nuisance
unknowns projected out, and made robust to what it assumes away: residuals of one
window are correlated (what the state correction does not absorb carries through it),
so each half-width is the larger of that and the window-clustered sandwich one, with
the small-sample corrections for G windows (CR1: x G / (G - 1); Student-t, G - 1 dof):
    V_cluster = H^-1 (sum_w J_w^T r_w r_w^T J_w) H^-1,  H = J^T J.
On the two-link arm (8 noise seeds, 6 s each) the Gauss-Newton intervals alone covered
kp, mass and damping in 75-88 % of runs; the clustered ones are the honest ones.

A Param is identifiable when all of these hold (else `note` says which failed):
  * finite interval, half-width <= rel_ci * max(|x|, 0.1 * scale): the data pin it down;
  * it is not at a bound of its prior range (there the linearization says nothing);
  * it is not confounded: its share of the weak right-singular vectors of the column-
    normalized J (singular values < 1e-3 of the largest) is below 1/4; the note names
    the Params it trades off against.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.special

WEAK = 1e-3
"""Relative singular value below which a direction of J counts as undetermined."""
SHARE = 0.25
"""A Param with more than this share of its unit vector in undetermined directions is confounded
(two Params that only act through their sum have 1/2 each)."""


@dataclass(frozen=True)
class Verdict:
    """The interval half-width [units of x] and the flag for one unknown."""

    half_width: float
    identifiable: bool
    note: str = ""


def assess(
    jac: np.ndarray,
    residual: np.ndarray,
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    names: Sequence[str],
    scale: np.ndarray,
    clusters: np.ndarray | None = None,
    rel_ci: float = 0.05,
    intervals=None,
    nuisance: int = 0,
) -> list[Verdict]:
    """One Verdict per column of jac (N, p) at x (p,) with residual (N,).

    Args:
        clusters: (N,) window id of each residual row, for the clustered correction.
        scale: (p,) typical magnitudes, the floor of the relative-width test.
        intervals: mujoco.sysid's calculate_intervals (injected so this stays testable).
        nuisance: unknowns projected out of the residual (window states): they take
            degrees of freedom that calculate_intervals' sigma^2 = |r|^2 / (N - p) counts.
    """
    p = jac.shape[1]
    if intervals is None:
        from sysid.backend import mujoco_sysid

        intervals = mujoco_sysid().calculate_intervals
    _, half = intervals([residual], jac)
    n = len(residual)
    dof = np.sqrt((n - p) / max(n - p - nuisance, 1))
    half = np.maximum(np.asarray(half, float) * dof, _cluster_half(jac, residual, clusters))
    norms = np.linalg.norm(jac, axis=0)
    share, partners = _weak_share(jac, norms)
    out = []
    for i in range(p):
        ref = max(abs(x[i]), 0.1 * scale[i])
        span = upper[i] - lower[i]
        at_bound = min(x[i] - lower[i], upper[i] - x[i]) <= 1e-3 * span
        if norms[i] == 0:
            out.append(Verdict(np.inf, False, "no logged signal depends on it"))
        elif share[i] > SHARE:
            names_ = ", ".join(names[j] for j in partners[i]) or "the others"
            out.append(Verdict(half[i], False, f"confounded with {names_}"))
        elif at_bound:
            out.append(Verdict(half[i], False, "at a bound of its prior range"))
        elif not np.isfinite(half[i]) or half[i] > rel_ci * ref:
            out.append(Verdict(half[i], False, f"95% interval ±{100 * half[i] / ref:.3g}% of its value"))
        else:
            out.append(Verdict(half[i], True))
    return out


def _cluster_half(jac: np.ndarray, r: np.ndarray, clusters: np.ndarray | None) -> np.ndarray:
    """(p,) window-clustered 95 % half-widths (CR1, Student-t with G - 1 dof), or zeros."""
    p = jac.shape[1]
    ids = np.unique(clusters) if clusters is not None else np.zeros(0)
    g = len(ids)
    if g <= p + 1:
        return np.zeros(p)
    hinv = np.linalg.pinv(jac.T @ jac)
    scores = np.stack([jac[clusters == c].T @ r[clusters == c] for c in ids])
    var = np.diag(hinv @ (scores.T @ scores) @ hinv) * g / (g - 1)
    return float(scipy.special.stdtrit(g - 1, 0.975)) * np.sqrt(np.maximum(var, 0.0))


def _weak_share(jac: np.ndarray, norms: np.ndarray) -> tuple[np.ndarray, list[list[int]]]:
    """Each column's weight in the weak right-singular vectors, and its partners there."""
    p = jac.shape[1]
    live = norms > 0
    share = np.zeros(p)
    partners: list[list[int]] = [[] for _ in range(p)]
    if live.sum() < 2:
        return share, partners
    cols = np.flatnonzero(live)
    _, s, vt = np.linalg.svd(jac[:, cols] / norms[cols], full_matrices=False)
    weak = s < WEAK * s[0]
    for k in np.flatnonzero(weak):
        v = vt[k]
        for a, i in enumerate(cols):
            share[i] += v[a] ** 2
            if v[a] ** 2 > 0.1:
                partners[i] += [int(cols[b]) for b in np.flatnonzero(v**2 > 0.1) if b != a]
    return share, [sorted(set(ps)) for ps in partners]
