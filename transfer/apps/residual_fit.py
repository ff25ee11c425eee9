"""`s2r residual fit`: learn what no Param expresses, Δ(s, a), from target logs.

    s2r residual fit robot=littledog logs=[train.mcap]                      # MLP ensemble
    s2r residual fit robot=littledog logs=[a.mcap,b.mcap] net.kind=graph    # shared per-joint module
    s2r residual fit logs=[train.mcap] identified=outputs/sysid/x/identified.yaml

Labels every logged transition with the joint torques that make the nominal (or
identified) simulator, with `set=` on top, reproduce it, fits a gated ensemble (`transfer.residual`), and
writes into the run directory: the model (`residual.pt`, or `out=`), `diagnostics.json`
(label statistics, validation R² with and without the gate, gate thresholds, the loss
history, timings) and `results.json` (the same without the history). Use the model with
`s2r residual eval model=...` and `s2r train residual=...`.
"""

from __future__ import annotations

import logging
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import set_values
from transfer.files import write_json
from transfer.residual.fit import TrainConfig
from transfer.residual.pipeline import FitSettings, fit_from_logs

log = logging.getLogger(__name__)


def settings(cfg: DictConfig) -> FitSettings:
    """FitSettings from the composed residual_fit config."""
    return FitSettings(
        kind=str(cfg.net.kind), features=None if cfg.net.features is None else tuple(cfg.net.features), hidden=tuple(int(h) for h in cfg.net.hidden),
        members=int(cfg.net.members), train=TrainConfig(**dict(OmegaConf.to_container(cfg.train, resolve=True))),  # type: ignore[arg-type]
        val_fraction=cfg.val_fraction, eps_nm=float(cfg.label.eps_nm), refine=int(cfg.label.refine), newton=int(cfg.label.newton),
        chunk=int(cfg.label.chunk), quantile=float(cfg.gate.quantile), zero_at=float(cfg.gate.zero_at),
        identified=cfg.identified, nthread=cfg.nthread, values=set_values(cfg))


@hydra_app("residual_fit")
def main(cfg: DictConfig, out: Path) -> dict:
    torch.set_num_threads(cfg.torch_threads)
    graph = load_robot(cfg.robot.name)
    logs = [cfg.logs] if isinstance(cfg.logs, str) else list(cfg.logs)
    model, report = fit_from_logs(graph, logs, settings(cfg))
    path = model.save(Path(cfg.out) if cfg.out else out / "residual.pt")
    write_json(out / "diagnostics.json", report)
    t, s = report["training"], report["seconds"]
    print(f"{graph.name} {model.kind} residual from {report['transitions']['train']} transitions "
          f"({report['episodes']['train']} episodes; {report['episodes']['val']} held out) against the "
          f"{report['against']} simulator -> {path}")
    print(f"labels: mean |tau| {report['labels']['mean_abs_nm']:.4f} N·m, replay fit {report['labels']['fit_vel_error']:.2e}; "
          f"validation R² {t['val_r2']:.3f} (gated {t['val_r2_gated']:.3f}), gate mean {t['val_gate_mean']:.3f}; "
          f"label {s['label']:.1f} s, fit {s['fit']:.1f} s")
    if t["no_signal"]:
        print(f"no signal: the residual explains none of the held-out transitions (validation R² {t['val_r2']:.3g}); "
              "these logs show no sim gap it can learn, so the model is saved switched off (zero output)")
    summary = {k: v for k, v in report.items() if k != "training"}
    summary["training"] = {k: v for k, v in t.items() if k != "history"}
    return {**summary, "model": str(path)}
