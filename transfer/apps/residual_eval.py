"""`s2r residual eval`: nominal, identified and sim + residual on held-out target logs.

    s2r residual eval model=outputs/residual_fit/x/residual.pt logs=[heldout.mcap]
    s2r residual eval model=residual.pt logs=[heldout.mcap] identified=identified.yaml horizon_s=2

Replays the held-out trajectories (not used for fitting) through every simulator (each
with `set=` on top of its own Params) and a persistence baseline: one-step error from each logged state, and open-loop error
against horizon from windows every `stride_s` (`transfer.residual.diagnostics`), split by
contact mode per foot, per joint and per body. Prints the headline table and writes
`results.json` (`one_step_error` [rad/s] and `open_loop_error_1s` [rad], each
{nominal, identified (if given), residual, persistence}, `open_loop_base_error_1s` [m],
`reduction_pct`, and every split under `methods`), PNG plots and the same numbers as
report.md and a self-contained report.html (`transfer.residual.report`) into the run directory.
"""

from __future__ import annotations

import logging
from pathlib import Path

import torch
from omegaconf import DictConfig

from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import set_values
from transfer.residual.model import ResidualModel
from transfer.residual.pipeline import evaluate_from_logs
from transfer.residual.report import write_report

log = logging.getLogger(__name__)


def format_table(results: dict) -> str:
    """The headline numbers, one row per method."""
    lines = [f"{'method':12s} {'one-step [rad/s]':>17s} {'open loop 1 s [rad]':>20s} {'base 1 s [m]':>13s}"]
    for m, v in results["one_step_error"].items():
        ol = results["open_loop_error_1s"].get(m)
        base = results["open_loop_base_error_1s"].get(m)
        lines.append(f"{m:12s} {v:17.5f} {'-' if ol is None else f'{ol:.5f}':>20s} "
                     f"{'-' if base is None else f'{base:.5f}':>13s}")
    red = results["reduction_pct"]
    if red:
        lines.append("residual vs nominal: " + ", ".join(f"{k} {-v:+.1f}%" for k, v in red.items()))
    return "\n".join(lines)


@hydra_app("residual_eval")
def main(cfg: DictConfig, out: Path) -> dict:
    torch.set_num_threads(cfg.torch_threads)
    graph = load_robot(cfg.robot.name)
    model = ResidualModel.load(cfg.model) if cfg.model else None
    logs = [cfg.logs] if isinstance(cfg.logs, str) else list(cfg.logs)
    results = evaluate_from_logs(graph, model, logs, cfg.identified, cfg.horizon_s, cfg.stride_s,
                                 cfg.contact_window, cfg.nthread, set_values(cfg))
    print(f"{graph.name} on {results['episodes']} held-out episodes ({', '.join(map(str, logs))})")
    print(format_table(results))
    if cfg.plots:
        from transfer.residual.plots import plot_report

        results["plots"] = [str(p) for p in plot_report(results["methods"], out)]
    write_report(results, out)
    return results
