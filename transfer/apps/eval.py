"""`s2r eval`: a controller (or, later, a trained policy) on every member of a target.

    s2r eval robot=littledog controller=trot target=littledog_b episodes=20
    s2r eval -m hydra/launcher=local robot=hopper,littledog target=auto

Prints the per-board table (success with 95% Wilson intervals, speed, falls), writes
`report.md`, `episodes.csv`/`episodes.json`, `summary.json`, PNG plots and
`results.json` (`rows`: one per body × target member × method; `pairwise`: tests
between methods) into the run directory.
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig

from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.evaluate import evaluate
from transfer.report import format_table, write_report
from transfer.targets import Target

log = logging.getLogger(__name__)


@hydra_app("eval")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target)
    method = cfg.method or cfg.controller._target_.rsplit(".", 1)[-1].removesuffix("Controller").lower()

    def make_controller(variant, model):
        return hydra.utils.instantiate(cfg.controller, graph=variant, model=model)

    log.info("evaluating %s on %s (%d members x %d episodes)", method, target.name, len(target.members), cfg.episodes)
    rows = evaluate(graph, target, make_controller, method, int(cfg.episodes), int(cfg.seed), cfg.nthread)
    report = write_report(rows, out, f"{graph.name} on {target.name}", np.random.default_rng(int(cfg.seed)))
    print(format_table(report["rows"]))
    return {"robot": graph.name, "target": target.name, "method": method, "episodes": int(cfg.episodes), **report}
