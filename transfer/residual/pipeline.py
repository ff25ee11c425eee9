"""Logs in, fitted residual or scored simulators out: what the two apps and the demo call.

    model, report = fit_from_logs(graph, ["train.mcap"], FitSettings(kind="mlp"))
    model.save("residual.pt")
    results = evaluate_from_logs(graph, model, ["heldout.mcap"], identified=None)
    results["one_step_error"]["nominal"], results["open_loop_error_1s"]["residual"]

`fit_from_logs` reads the logs (`transfer.residual.data`), holds out `val_fraction` of
the episodes for early stopping and the gate, labels every transition against the
nominal simulator or, with `identified`, the identified one (`transfer.residual.labels`),
fits and calibrates the model (`transfer.residual.fit`). The model file remembers the
Params it was fitted against (`base_values`), and evaluation applies them to the
"residual" simulator. `values` (the apps' `set=`) go on top of the identified Params in
fitting (and so into `base_values`), and on top of every simulator's in evaluation: they win.

`evaluate_from_logs` scores persistence, nominal, identified (if given) and nominal (or
identified) + residual on held-out logs (`transfer.residual.diagnostics`) and puts the
headline numbers on top: `one_step_error` (mean |joint velocity error| after one control
step [rad/s]) and `open_loop_error_1s` (mean |joint position error| after 1 s open loop
[rad]), each {method: value}; `open_loop_base_error_1s` [m]; `reduction_pct` of the
residual against the nominal simulator.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from robots.errors import UserError
from robots.graph import BodyGraph
from transfer.parameter_set import overlay
from transfer.residual.data import Transitions, identified_values, load_logs, split_episodes
from transfer.residual.diagnostics import Method, compare
from transfer.residual.features import JointLayout
from transfer.residual.fit import TrainConfig, fit_residual
from transfer.residual.hook import ResidualHook
from transfer.residual.labels import label_transitions
from transfer.residual.model import ResidualModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FitSettings:
    """Everything `fit_from_logs` needs besides the robot and the logs."""

    kind: str = "mlp"
    features: tuple[str, ...] | None = None  # None: the kind's default (features.DEFAULT_FEATURES)
    hidden: tuple[int, ...] = (64, 64)
    members: int = 5
    train: TrainConfig = field(default_factory=TrainConfig)
    val_fraction: float = 0.25
    eps_nm: float = 0.02  # finite-difference push for the label Jacobian [N·m]
    newton: int = 2  # Gauss–Newton steps, each with a fresh finite-difference Jacobian
    refine: int = 1  # chord steps after them
    chunk: int = 256  # transitions labelled per Batch
    quantile: float = 0.99
    zero_at: float = 2.0
    identified: str | None = None  # identified.yaml: fit against the identified simulator
    nthread: int | None = 1
    values: dict = field(default_factory=dict)  # ParameterSet entries on top of identified's (set=)


def fit_from_logs(graph: BodyGraph, logs: Sequence[str | Path], s: FitSettings = FitSettings()
                  ) -> tuple[ResidualModel, dict]:
    """A fitted, gated model and its diagnostics report (timings, label fit, validation)."""
    t0 = time.perf_counter()
    episodes, setup = load_logs(logs, graph, s.nthread)
    ident = identified_values(s.identified)
    setup = setup.with_values(overlay(ident, s.values))
    train_eps, val_eps = split_episodes(episodes, s.val_fraction, np.random.default_rng(s.train.seed))
    train, val = Transitions.from_episodes(train_eps), Transitions.from_episodes(val_eps) if val_eps else None
    layout = JointLayout.from_model(setup.graph, setup.sim(1).model)
    t1 = time.perf_counter()
    tau, fit_err = label_transitions(setup, layout, train, s.eps_nm, s.refine, s.chunk, s.newton)
    val_tau = label_transitions(setup, layout, val, s.eps_nm, s.refine, s.chunk, s.newton)[0] if val is not None else None
    t2 = time.perf_counter()
    torch.manual_seed(s.train.seed)  # the members' initial weights: seeded, so a fit is reproducible
    model = ResidualModel.build(s.kind, layout.names, s.features, s.hidden, s.members, s.zero_at, robot=graph.name,
                                base_values=setup.values, control_dt_s=float(graph.meta.control_dt_s),
                                logs=[str(p) for p in logs])
    training = fit_residual(model, layout, train, tau, val, val_tau, s.train, s.quantile)
    t3 = time.perf_counter()
    report = {
        "robot": graph.name, "kind": s.kind, "episodes": {"train": len(train_eps), "val": len(val_eps)},
        "transitions": {"train": len(train), "val": 0 if val is None else len(val)},
        "labels": {"mean_abs_nm": float(np.nanmean(np.abs(tau))), "per_joint_std_nm": dict(zip(layout.names, np.nanstd(tau, 0).tolist())),
                   "fit_vel_error": float(np.nanmean(fit_err)), "unlabelled": int(np.isnan(tau[:, 0]).sum())},
        "training": training, "against": ("identified" if ident else "nominal") + (" + set" if s.values else ""), "base_values": setup.values,
        "seconds": {"read": t1 - t0, "label": t2 - t1, "fit": t3 - t2, "total": t3 - t0},
    }
    return model, report


def evaluate_from_logs(graph: BodyGraph, model: ResidualModel | None, logs: Sequence[str | Path],
                       identified: str | None = None, horizon_s: float = 1.0, stride_s: float = 0.25,
                       contact_window: int = 2, nthread: int | None = 1, values: dict | None = None) -> dict:
    """Headline numbers and the full comparison on held-out logs (see module docstring)."""
    if horizon_s < 1.0:
        raise UserError(f"horizon_s={horizon_s}: the 1 s open-loop error needs horizon_s >= 1")
    t0 = time.perf_counter()
    episodes, setup = load_logs(logs, graph, nthread)
    values = dict(values or {})
    methods = {"nominal": Method(setup.with_values(values))}
    ident = identified_values(identified)
    if ident:
        methods["identified"] = Method(setup.with_values(overlay(ident, values)))
    if model is not None:
        base = dict(model.config.get("base_values") or {})
        if base and model.config.get("robot") != graph.name:
            log.warning("the residual was fitted on %s against Params %s: not applied to %s",
                        model.config.get("robot"), base, graph.name)
            base = {}
        methods["residual"] = Method(setup.with_values(overlay(base, values)), ResidualHook(model))
    layout = JointLayout.from_model(setup.graph, setup.sim(1).model)
    report = compare(methods, episodes, layout, horizon_s, stride_s, contact_window)
    dt = graph.meta.control_dt_s
    k = int(round(1.0 / dt)) - 1
    names = list(report)
    one = {m: report[m]["one_step"]["joint_vel_rad_s"] for m in names}
    curve = {m: report[m]["open_loop"]["curve_joint_pos_rad"] for m in names}
    ol = {m: curve[m][k] if len(curve[m]) > k else None for m in names}
    base = {m: report[m]["open_loop"]["curve_base_pos_m"][k] for m in names
            if len(report[m]["open_loop"].get("curve_base_pos_m", [])) > k}
    reduction = {}
    if "residual" in one and one["nominal"]:
        reduction["one_step"] = 100.0 * (1.0 - one["residual"] / one["nominal"])
        ol_res, ol_nom = ol.get("residual"), ol.get("nominal")
        if ol_nom and ol_res is not None:
            reduction["open_loop_1s"] = 100.0 * (1.0 - ol_res / ol_nom)
        if base.get("nominal") and "residual" in base:
            reduction["open_loop_base_1s"] = 100.0 * (1.0 - base["residual"] / base["nominal"])
    return {
        "robot": graph.name, "logs": [str(p) for p in logs], "episodes": len(episodes),
        "one_step_error": one, "open_loop_error_1s": ol, "open_loop_base_error_1s": base,
        "units": {"one_step_error": "rad/s: mean |joint velocity error| after one control step",
                  "open_loop_error_1s": "rad: mean |joint position error| after 1 s open loop",
                  "open_loop_base_error_1s": "m: mean base position error after 1 s open loop"},
        "reduction_pct": reduction, "model": None if model is None else {"kind": model.kind, "robot": model.config.get("robot")},
        "methods": report, "seconds": time.perf_counter() - t0,
    }
