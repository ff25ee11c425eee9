"""Fit a ResidualModel to labelled transitions, then calibrate its gate.

    model = ResidualModel.build("mlp", layout.names)
    report = fit_residual(model, layout, train, train_tau, val, val_tau, TrainConfig(steps=3000))
    report["val_r2"], report["val_gate_mean"], report["best_step"]

Standardization comes from the training transitions (features; labels in units of each
joint's torque limit, see `transfer.residual.model`). Each ensemble member draws its own
minibatches (a bootstrap in effect) from the same data and minimizes the mean squared
error of the normalized torque with Adam; every `eval_every` steps the mean validation
loss is measured and the best weights are kept (early stopping without a patience
knob). The gate is then calibrated: its support from the training inputs, its
thresholds at `quantile` of the validation inputs' distances and ensemble spreads.
Validation transitions are whole held-out episodes (`split_episodes`), never rows of
training episodes: neighbouring rows are nearly the same state.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import torch

from transfer.residual.data import Transitions
from transfer.residual.features import JointLayout, features
from transfer.residual.model import ResidualModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig:
    """Optimizer settings; steps are minibatch updates of every member at once."""

    steps: int = 3000
    batch: int = 512
    lr: float = 3e-3
    weight_decay: float = 1e-5
    eval_every: int = 100
    seed: int = 0


def _tensors(model: ResidualModel, layout: JointLayout, tr: Transitions, tau: np.ndarray):
    j, b = features(layout, tr.qpos, tr.qvel, tr.ctrl, tr.prev_ctrl, model.feature_names)
    ok = np.isfinite(tau).all(1)
    y = tau[ok] / layout.torque_scale
    as_t = lambda a: torch.as_tensor(a, dtype=torch.float32)  # noqa: E731
    return as_t(j[ok]), as_t(b[ok]), as_t(y)


def _stats(x: torch.Tensor, dims: tuple[int, ...]) -> tuple[torch.Tensor, torch.Tensor]:
    std = x.std(dim=dims)
    return x.mean(dim=dims), torch.where(std > 1e-6, std, torch.ones_like(std))


MIN_VAL_R2 = 0.0
"""A fit whose validation R² is not above this learnt nothing: it is switched off (zero output)."""


def fit_residual(model: ResidualModel, layout: JointLayout, train: Transitions, train_tau: np.ndarray,
                 val: Transitions | None, val_tau: np.ndarray | None, cfg: TrainConfig = TrainConfig(),
                 quantile: float = 0.99) -> dict:
    """Train model in place on (train, train_tau); early stopping and gate on val (see module docstring)."""
    model.check_layout(layout)
    start = time.perf_counter()
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    jt, bt, yt = _tensors(model, layout, train, train_tau)
    if val is None or val_tau is None or not len(val):
        log.warning("no validation episodes: early stopping and gate thresholds use the training data")
        jv, bv, yv = jt, bt, yt
    else:
        jv, bv, yv = _tensors(model, layout, val, val_tau)
    per_joint = model.kind == "mlp"
    with torch.no_grad():
        mean, std = _stats(jt, (0,) if per_joint else (0, 1))
        model.joint_mean.copy_(mean.reshape(model.joint_mean.shape))
        model.joint_std.copy_(std.reshape(model.joint_std.shape))
        model.base_mean.copy_(_stats(bt, (0,))[0])
        model.base_std.copy_(_stats(bt, (0,))[1])
        model.out_scale.copy_(_stats(yt, (0,) if per_joint else (0, 1))[1].reshape(model.out_scale.shape))
    adj = torch.as_tensor(layout.adjacency, dtype=torch.float32)
    yt_n, yv_n = yt / model.out_scale, yv / model.out_scale
    opt = torch.optim.Adam(model.net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    k = int(model.config["members"])
    best, best_loss, best_step, history = None, float("inf"), 0, []
    model.train()
    for step in range(1, cfg.steps + 1):
        idx = torch.randint(len(yt_n), (k, min(cfg.batch, len(yt_n))), generator=gen)
        pred, _ = model.outputs(jt[idx], bt[idx], adj)
        loss = ((pred - yt_n[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % cfg.eval_every == 0 or step == cfg.steps:
            with torch.no_grad():
                v = float(((model.outputs(jv, bv, adj)[0] - yv_n) ** 2).mean())
            history.append({"step": step, "train_loss": float(loss.detach()), "val_loss": v})
            if v < best_loss:
                best_loss, best_step = v, step
                best = {n: p.detach().clone() for n, p in model.net.state_dict().items()}
    if best is not None:
        model.net.load_state_dict(best)
    model.eval()
    with torch.no_grad():
        yv_pred, xv = model.outputs(jv, bv, adj)
        _, xt = model.outputs(jt, bt, adj)
        std = yv_pred.std(0) if k > 1 else torch.zeros_like(yv_pred[0])
        model.gate.calibrate(xt, xv, std, quantile)
        g = model.gate(xv, std)
        resid = yv_n - yv_pred.mean(0)
        r2 = 1.0 - float((resid**2).mean() / ((yv_n - yv_n.mean(0)) ** 2).mean().clamp_min(1e-12))
        gated = yv_n - g * yv_pred.mean(0)
        r2_gated = 1.0 - float((gated**2).mean() / ((yv_n - yv_n.mean(0)) ** 2).mean().clamp_min(1e-12))
    seconds = time.perf_counter() - start
    log.info("fitted %s residual: val R² %.3f (gated %.3f), best step %d of %d, %.1f s", model.kind, r2, r2_gated,
             best_step, cfg.steps, seconds)
    no_signal = not r2 > MIN_VAL_R2
    if no_signal:
        # worse than predicting the mean on held-out transitions: nothing learnt, fall back to physics
        with torch.no_grad():
            model.zero()
        log.warning("the residual explains none of the validation transitions (R² %.3g <= %g): no sim gap it can "
                    "learn from these logs; the model is saved switched off (zero output, the physics alone)",
                    r2, MIN_VAL_R2)
    return {"kind": model.kind, "train_transitions": len(yt), "val_transitions": len(yv), "val_r2": r2,
            "no_signal": no_signal,
            "val_r2_gated": r2_gated, "val_gate_mean": float(g.mean()), "val_gate_zero_fraction": float((g == 0).float().mean()),
            "best_step": best_step, "best_val_loss": best_loss, "seconds": seconds, "history": history,
            "distance_threshold": float(model.gate.distance_threshold), "std_threshold": float(model.gate.std_threshold)}
