"""Window initial states as nuisance unknowns: logged states are noisy too.

    recentre(replay, numbers)        # one Gauss-Newton step per window, then project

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
takes that Gauss-Newton step on each window's state (kept only if it lowers the
window's cost), so the next linearization is about a better estimate, and down-weights
windows the model cannot follow; the trajectory fit alternates it with fitting the
Params. Taking the step before the Params are roughly right lets the states absorb the
model's error (4-8 noise stds of correction in a probe, and damping at its bound), so
the first round only projects. Cost: 2 nv + 1 rollouts of each window per call, all
candidates of a window in one `mujoco.rollout` call.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np
from mujoco import rollout

from sysid import data
from sysid.methods.replay import Replay

STEP = 0.5
"""Finite-difference step in units of the sensor noise (a secant over the noise scale)."""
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


def recentre(replay: Replay, numbers: Mapping[str, float], step: float = STEP, move: bool = True) -> dict[str, float]:
    """Step every window's initial state, set its projection and its weight (module docstring).

    A state step is kept only if it lowers the window's cost |r|^2 + |d|^2 (else halved,
    twice, else dropped): where a contact makes or breaks, the linearization can point
    far off. Then each window's weight: 1, or (c / rms)^2 for a window whose marginal
    residual rms exceeds c = ROBUST times the median (a Cauchy-like window weight), so
    that windows the model cannot follow (a slip the nuisance step cannot undo) do not
    pull the Params.

    Returns:
        rms of the residual before, of the state corrections (noise units), and the
        number of down-weighted windows.
    """
    problem = replay.problem
    model = replay.build_model(replay.parameters(numbers, []))
    n = 2 * model.nv
    datas = [mujoco.MjData(model) for _ in range(replay.nthread)]
    eye = np.eye(n)
    before, marginal = [], []
    for i, w in enumerate(replay.windows):
        ep = problem.episodes[w.episode]
        base = replay.states[i]
        ctrl = data.physics_ctrl(ep, w, problem.substeps)[:-1][None]
        _, qpos, qvel = data.measured(ep, w)
        meas = np.hstack([qpos, qvel])

        def errors(starts, ctrl=ctrl, meas=meas, w=w):
            states, _ = rollout.rollout(model, datas, np.asarray(starts), ctrl, persistent_pool=True)
            return np.array([replay.weighted_error(replay.predicted_rows(s, w.rows), meas) for s in states])

        rows = errors([base] + [perturb(model, base, step * eye[k] * replay.sigma) for k in range(n)])
        r0, prior = rows[0], replay.prior[i]
        sens = (rows[1:] - r0).T / step  # (L, n): r(d + dd) ~ r0 + sens dd
        design = np.vstack([sens, eye])
        r_now = r0
        if move:
            dd = -np.linalg.lstsq(design, np.concatenate([r0, prior]), rcond=None)[0]
            cost = r0 @ r0 + prior @ prior
            for _ in range(3):
                trial = perturb(model, base, dd * replay.sigma)
                r_try = errors([trial])[0]
                if r_try @ r_try + (prior + dd) @ (prior + dd) < cost:
                    replay.states[i], replay.prior[i], r_now = trial, prior + dd, r_try
                    break
                dd = dd / 2
        basis = np.linalg.qr(design)[0]
        replay.basis[i] = basis
        b = np.concatenate([r_now, replay.prior[i]])
        marginal.append(float(np.sqrt(np.mean((b - basis @ (basis.T @ b)) ** 2))))
        before.append(np.mean(r0**2))
    marginal_ = np.asarray(marginal)
    c = ROBUST * float(np.median(marginal_))
    replay.weight = list(np.where(marginal_ > c, (c / marginal_) ** 2, 1.0))
    replay.rebuild()
    prior_all = np.concatenate(replay.prior) if replay.prior else np.zeros(1)
    return {"rms_before": float(np.sqrt(np.mean(before))), "prior_rms": float(np.sqrt(np.mean(prior_all**2))),
            "downweighted": int(np.sum(marginal_ > c))}
