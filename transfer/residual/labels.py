"""Labels for Δ: the joint torques that make the simulator reproduce each logged step.

    tau, fit = label_transitions(setup, layout, tr, eps_nm=0.02, refine=1, newton=2)
    # tau (M, J) [N·m]: constant over the control step, written to qfrc_applied
    # fit (M,): |v_sim(tau) − v_logged| left over, mean over dofs [rad/s, m/s]

For each transition (s_t, a_t, s_{t+1}) the label is the generalized force τ on the
actuated joints' dofs, held for the whole control step, that brings the simulator's next
velocity v(τ) closest to the logged one over *all* dofs (base included, so a torque the
joints cannot tell from a contact force is not blamed on them): min_τ ‖v(τ) − v_{t+1}‖².
Every transition is solved at once in a Batch of (J + 1)·chunk simulations: the
simulator from s_t under a_t with τ and with each joint pushed by `eps_nm` gives the
Jacobian B = ∂v/∂τ by forward differences, and a Gauss–Newton step
τ ← τ + B⁺ (v_{t+1} − v(τ)) solves the linearized problem. `newton` such steps (each with
B at the current τ), then `refine` chord steps (re-simulate at τ, keep B), take out what
is nonlinear: a contact that switches within the step, a saturating servo. On a known
synthetic residual (tests/test_residual.py) one step leaves 4 % error on average, two
steps 1 % (the median is exact to 1e-11 N·m).
Positions are left out: at a control step of 10 ms the velocity carries the force, and
position residuals would trade velocity accuracy for little (they are reported).

Cost: (J + 1)·newton + refine control steps per transition; 8000 LittleDog transitions
with newton=2 take about 30 s on one core. Transitions whose replay diverges get NaN
labels, and so do the first rows of a delayed robot's log, whose delay history the log
does not hold (`transfer.replay.covered`). Every transition starts from its logged state
with the delay history rebuilt (`transfer.replay.set_logged_state`).
"""

from __future__ import annotations

import logging

import numpy as np

from transfer.replay import covered, set_logged_state
from transfer.residual.data import ReplaySetup, Transitions
from transfer.residual.features import JointLayout
from transfer.sim import Sim

log = logging.getLogger(__name__)


def set_transitions(sim: Sim, tr: Transitions, rows: np.ndarray, copies: int = 1) -> None:
    """Every environment of sim at the logged start of a transition (each repeated `copies` times)."""
    rep = (lambda a: np.repeat(a[rows], copies, 0)) if copies > 1 else (lambda a: a[rows])  # noqa: E731
    set_logged_state(sim, rep(tr.qpos), rep(tr.qvel), rep(tr.time), rep(tr.hist_time), rep(tr.hist_ctrl),
                     rep(tr.hist_len))


def label_transitions(setup: ReplaySetup, layout: JointLayout, tr: Transitions, eps_nm: float = 0.02,
                      refine: int = 1, chunk: int = 256, newton: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Labels τ (M, J) and their leftover velocity error (M,) (see module docstring)."""
    n_j = layout.num_joints
    m = len(tr)
    chunk = max(1, min(chunk, m))
    wide = setup.sim(chunk * (n_j + 1))
    narrow = setup.sim(chunk) if refine > 0 else None
    push = np.zeros((n_j + 1, n_j))
    push[1:] = eps_nm * np.eye(n_j)
    tau = np.full((m, n_j), np.nan)
    fit = np.full(m, np.nan)
    for start in range(0, m, chunk):
        rows = np.arange(start, min(start + chunk, m))
        pad = np.resize(rows, chunk)  # the last chunk repeats rows to fill the batch
        u, v1 = tr.ctrl[pad], tr.next_qvel[pad]
        t = np.zeros((chunk, n_j))
        bad = np.zeros(chunk, bool)
        for _ in range(max(1, newton)):
            set_transitions(wide, tr, pad, n_j + 1)
            wide.qfrc_applied[:, layout.dof] = (t[:, None, :] + push[None]).reshape(-1, n_j)
            wide.step(np.repeat(u, n_j + 1, 0))
            out = wide.qvel.reshape(chunk, n_j + 1, -1)
            bad |= wide.diverged.reshape(chunk, n_j + 1).any(1)
            jac = np.transpose(out[:, 1:] - out[:, :1], (0, 2, 1)) / eps_nm  # (chunk, nv, J)
            pinv = np.linalg.pinv(jac)
            gap = v1 - out[:, 0]
            t = t + np.einsum("cjv,cv->cj", pinv, gap)
        err = np.abs(gap).mean(1)
        for _ in range(refine):
            assert narrow is not None
            set_transitions(narrow, tr, pad)
            narrow.qfrc_applied[:, layout.dof] = t
            narrow.step(u)
            bad |= narrow.diverged
            gap = v1 - narrow.qvel
            t = t + np.einsum("cjv,cv->cj", pinv, gap)
            err = np.abs(gap).mean(1)
        t[bad] = np.nan
        k = len(rows)
        t[:k][~covered(narrow if narrow is not None else wide, tr.hist_len[rows])] = np.nan
        tau[rows], fit[rows] = t[:k], err[:k]
    if np.isnan(tau).any():
        log.warning("%d of %d transitions diverged in replay: no label", int(np.isnan(tau[:, 0]).sum()), m)
    return tau, fit
