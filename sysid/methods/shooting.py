"""Window initial states as nuisance unknowns: logged states are noisy too.

    recentre(replay, numbers)        # damped Gauss-Newton steps per window, then project

A window replayed from a logged state starts from that state's sensor noise: a joint
1 mrad off is a torque kick through the servo, a base 1 mm low a contact transient,
and a fit that takes the logged state as exact biases the Params that shape those
transients (damping and armature doubled, kp and mass +8 % in a probe with 1 mrad and
0.02 rad/s noise; exact to 1e-6 without noise). So each window's initial state is an
unknown too, with the logged state as its prior (deviation d in units of the noise,
d ~ N(0, I)), and the Params are fitted on the residual with those unknowns
marginalized out, in the linearized (variable-projection) form:

    S_w = d r_w / d d          (finite differences, one rollout per state direction)
    r~_w = (I - Q_w Q_w^T) [r_w(theta); d_w],   Q_w = orthonormal basis of [S_w; I]

which is min over the state correction of |r_w + S_w dd|^2 + |d_w + dd|^2. `recentre` also
moves each window's state towards that minimum (up to `INNER` chord steps on S_w, each
the best of a Levenberg-Marquardt damping path, kept only if it lowers the window's
cost), so the next linearization is about a better estimate, and down-weights windows
the model cannot follow; the trajectory fit alternates it with fitting the Params.
Taking the step before the Params are roughly right lets the states absorb the model's
error (4-8 noise stds of correction in a probe, and damping at its bound), so the first
round only projects. Cost: 2 nv + 1 rollouts of each window per call for S_w, and
5 per chord step, the rollouts of all windows in one batch (`sysid.methods.batch`).
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from sysid.methods.replay import Replay

STEP = 0.5
"""Finite-difference step in units of the sensor noise (a secant over the noise scale)."""
INNER = 3
"""Chord steps per window and call: with one, the states of the acceptance run were still
settling after seven rounds (replay rms 1.96, 1.22, 1.11, 1.087 noise std at the true Params)
and the Params drifted with them."""
ROBUST = 1.5
"""Windows whose marginal residual rms exceeds this many times the median are down-weighted."""


def perturb(model: mujoco.MjModel, state: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """state (mjSTATE_FULLPHYSICS) moved by delta = (dqpos in velocity coordinates, dqvel)."""
    nq, nv = model.nq, model.nv
    out = state.copy()
    qpos = out[1 : 1 + nq].copy()
    mujoco.mj_integratePos(model, qpos, np.ascontiguousarray(delta[:nv]), 1.0)
    out[1 : 1 + nq] = qpos
    out[1 + nq : 1 + nq + nv] += delta[nv:]
    return out


DAMPING = (0.0, 1.0, 10.0, 100.0)
"""Levenberg-Marquardt damping of the state steps tried at once, relative to the mean
curvature tr(S^T S) / n; the Gauss-Newton step (0) is also tried at half length."""


def _damped_steps(sens: np.ndarray, r: np.ndarray, prior: np.ndarray) -> list[np.ndarray]:
    """Candidate state steps dd (noise units) minimizing |r + S dd|^2 + |prior + dd|^2 + lambda |dd|^2.

    A path from the Gauss-Newton step to short gradient-like steps: where a contact makes
    or breaks, the Gauss-Newton step can jump to a far worse basin (17 noise stds of
    correction in one window of the acceptance logs, at 2.4 times the cost a short step reaches).
    """
    n = sens.shape[1]
    hess = sens.T @ sens + np.eye(n)
    grad = sens.T @ r + prior
    scale = float(np.trace(hess)) / n
    steps = [-np.linalg.solve(hess + lam * scale * np.eye(n), grad) for lam in DAMPING]
    return steps + [steps[0] / 2]


def recentre(replay: Replay, numbers: Mapping[str, float], step: float = STEP, move: bool = True,
             inner: int = INNER) -> dict[str, float]:
    """Step every window's initial state, set its projection and its weight (module docstring).

    Up to `inner` Gauss-Newton steps per window, all on the sensitivities at its current
    state (chord steps: one rollout per trial, not 2 nv + 1); each is the best of a damping
    path (`_damped_steps`) and kept only if it lowers the window's cost |r|^2 + |d|^2, else
    the window stops: where a contact makes or breaks, the linearization can point far off.
    Then each window's weight: 1, or (c / rms)^2 for a window whose marginal
    residual rms exceeds c = ROBUST times the median (a Cauchy-like window weight), so
    that windows the model cannot follow (a slip the nuisance step cannot undo) do not
    pull the Params. The windows are independent: every window's sensitivity rollouts go
    in one batch (`sysid.methods.batch`), and each chord step's trials of the windows still
    stepping in another.

    Returns:
        rms of the residual before, of the state corrections (noise units), and the
        number of down-weighted windows.
    """
    model = replay.build_model(replay.parameters(numbers, []))
    n = 2 * model.nv
    nwin = len(replay.windows)
    eye = np.eye(n)

    def errors(starts: list[np.ndarray], which: list[int]) -> list[np.ndarray]:
        return replay.errors([model] * len(starts), np.array(starts), np.array(which, dtype=int))

    # every window's sensitivity rollouts in one batch: its state, then each direction
    starts = [s for base in replay.states for s in [base] + [perturb(model, base, step * eye[k] * replay.sigma)
                                                            for k in range(n)]]
    flat = errors(starts, [i for i in range(nwin) for _ in range(n + 1)])
    rows = [np.array(flat[i * (n + 1) : (i + 1) * (n + 1)]) for i in range(nwin)]
    r0 = [r[0] for r in rows]
    sens = [(r[1:] - r[0]).T / step for r in rows]  # (L, n): r(d + dd) ~ r0 + sens dd
    r_now = list(r0)
    stepping = list(range(nwin)) if move else []
    for _ in range(inner):
        # a chord step: the sensitivities of the first linearization, the residual of now
        if not stepping:
            break
        steps = {i: _damped_steps(sens[i], r_now[i], replay.prior[i]) for i in stepping}
        trials = {i: [perturb(model, replay.states[i], dd * replay.sigma) for dd in steps[i]] for i in stepping}
        r_try = errors([t for i in stepping for t in trials[i]], [i for i in stepping for _ in trials[i]])
        still, at = [], 0
        for i in stepping:
            prior, mine = replay.prior[i], r_try[at : at + len(trials[i])]
            at += len(trials[i])
            costs = [r @ r + (prior + dd) @ (prior + dd) for dd, r in zip(steps[i], mine)]
            k = int(np.argmin(costs))
            if costs[k] >= (1.0 - 1e-4) * (r_now[i] @ r_now[i] + prior @ prior):
                continue
            replay.states[i], replay.prior[i], r_now[i] = trials[i][k], prior + steps[i][k], mine[k]
            still.append(i)
        stepping = still
    before, marginal = [], []
    for i in range(nwin):
        basis = np.linalg.qr(np.vstack([sens[i], eye]))[0]
        replay.basis[i] = basis
        b = np.concatenate([r_now[i], replay.prior[i]])
        marginal.append(float(np.sqrt(np.mean((b - basis @ (basis.T @ b)) ** 2))))
        before.append(np.mean(r0[i] ** 2))
    marginal_ = np.asarray(marginal)
    c = ROBUST * float(np.median(marginal_))
    replay.weight = list(np.where(marginal_ > c, (c / marginal_) ** 2, 1.0))
    replay.rebuild()
    prior_all = np.concatenate(replay.prior) if replay.prior else np.zeros(1)
    return {"rms_before": float(np.sqrt(np.mean(before))), "prior_rms": float(np.sqrt(np.mean(prior_all**2))),
            "downweighted": int(np.sum(marginal_ > c))}
