"""Replay logged target trajectories through a simulator: one step, and open loop.

    nq, nv = one_step(setup, tr, hook)                     # predicted s_{t+1} from logged s_t, a_t
    ol = open_loop(setup, episodes, horizon=100, stride=25, hook=hook)
    ol.pred_qpos, ol.true_qpos                             # (W, horizon + 1, nq), index 0 = start

`one_step` starts every prediction from a logged state (the simulator reset, then
placed there) with the logged command; `open_loop` starts a window every `stride`
control steps of every episode that has `horizon` more rows, and feeds the simulator
its own states with the logged commands (`delta_models.recursive_error`'s protocol, on
the full simulator). With a hook (the residual), the hook is told each start's previous
command. A window whose simulation diverges is flagged in `diverged` and its rows after
the divergence are meaningless; the diagnostics leave it out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from transfer.replay import rows_before, set_logged_state
from transfer.residual.data import ReplaySetup, Transitions
from transfer.residual.hook import ResidualHook
from transfer.residual.labels import set_transitions
from transfer.rollouts import Episode


def one_step(setup: ReplaySetup, tr: Transitions, hook: ResidualHook | None = None,
             chunk: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """Predicted (next_qpos (M, nq), next_qvel (M, nv)) from each logged transition's start."""
    m = len(tr)
    chunk = max(1, min(chunk, m))
    sim = setup.sim(chunk, step_hooks=[hook] if hook is not None else ())
    qpos, qvel = np.zeros_like(tr.next_qpos), np.zeros_like(tr.next_qvel)
    for start in range(0, m, chunk):
        rows = np.arange(start, min(start + chunk, m))
        pad = np.resize(rows, chunk)
        set_transitions(sim, tr, pad)
        if hook is not None:
            hook.start(tr.prev_ctrl[pad])
        sim.step(tr.ctrl[pad])
        qpos[rows], qvel[rows] = sim.qpos[: len(rows)], sim.qvel[: len(rows)]
    return qpos, qvel


@dataclass(frozen=True)
class OpenLoop:
    """Open-loop windows: which episode and row each starts at, and both trajectories."""

    episode: np.ndarray  # (W,)
    start: np.ndarray  # (W,) first row
    pred_qpos: np.ndarray  # (W, H + 1, nq)
    pred_qvel: np.ndarray  # (W, H + 1, nv)
    true_qpos: np.ndarray
    true_qvel: np.ndarray
    diverged: np.ndarray  # (W,) bool


def windows(episodes: Sequence[Episode], horizon: int, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """(episode, start) of every window of horizon steps, every stride rows."""
    pairs = [(i, s) for i, ep in enumerate(episodes) for s in range(0, ep.steps - horizon, max(1, stride))]
    if not pairs:
        return np.zeros(0, int), np.zeros(0, int)
    e, s = np.array(pairs).T
    return e, s


def open_loop(setup: ReplaySetup, episodes: Sequence[Episode], horizon: int, stride: int,
              hook: ResidualHook | None = None, persistence: bool = False) -> OpenLoop:
    """Open-loop replays of every window (persistence=True: the no-change baseline instead)."""
    ep_idx, starts = windows(episodes, horizon, stride)
    sig = [{k: np.asarray(ep.signals[k], dtype=float) for k in ("qpos", "qvel", "ctrl")} for ep in episodes]
    rows = starts[:, None] + np.arange(horizon + 1)
    cut = {k: np.stack([sig[e][k][r] for e, r in zip(ep_idx, rows)]) if len(ep_idx) else np.zeros((0, horizon + 1, 0))
           for k in ("qpos", "qvel", "ctrl")}
    true_q, true_v = cut["qpos"], cut["qvel"]
    w = len(ep_idx)
    if persistence or w == 0:
        reps = lambda a: np.repeat(a[:, :1], horizon + 1, axis=1)  # noqa: E731
        return OpenLoop(ep_idx, starts, reps(true_q), reps(true_v), true_q, true_v, np.zeros(w, bool))
    sim = setup.sim(w, step_hooks=[hook] if hook is not None else ())
    hist = [rows_before(episodes[e].signals["time"], sig[e]["ctrl"], np.array([s])) for e, s in zip(ep_idx, starts)]
    set_logged_state(sim, true_q[:, 0], true_v[:, 0], np.array([episodes[e].signals["time"][s] for e, s in zip(ep_idx, starts)]),
                     *(np.concatenate(part) for part in zip(*hist)))
    if hook is not None:
        hook.start(np.stack([sig[e]["ctrl"][max(s - 1, 0)] for e, s in zip(ep_idx, starts)]))
    pred_q, pred_v = np.empty_like(true_q), np.empty_like(true_v)
    pred_q[:, 0], pred_v[:, 0] = true_q[:, 0], true_v[:, 0]
    diverged = np.zeros(w, bool)
    for h in range(horizon):
        sim.step(cut["ctrl"][:, h])
        diverged |= sim.diverged
        pred_q[:, h + 1], pred_v[:, h + 1] = sim.qpos, sim.qvel
    return OpenLoop(ep_idx, starts, pred_q, pred_v, true_q, true_v, diverged)
