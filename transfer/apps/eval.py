"""`s2r eval`: baselines and trained policies on every member of a held-out target.

    s2r eval robot=littledog controller=trot target=littledog_b episodes=20
    s2r eval target=littledog_b run=outputs/train/A              # the policy and the trot
    s2r eval 'runs={dr:outputs/train/A,none:outputs/train/B}' baseline=false
    s2r eval -m hydra/launcher=local robot=hopper,littledog
    s2r eval -m robot=solo12,go1 run=multirun/train/S         # each robot's run of a training sweep

    s2r eval 'methods={toy:{_target_:mymodule.ToyController}}'     # a new method: one module + one config

Every method (`transfer.methods.Method`) runs on the same members and the same seeded
episodes, so the per-body table compares them directly; `set={addr: value}` is applied on
top of every member's Params (`Target.with_set`: it wins where both name one). Method names: the baseline's
(`trot`, `hop`, `stand`), the keys of `methods` and `runs`, and for `run=DIR` the method
the run recorded when it trained (`dr`, `none`, `sysid`, `adaptive`; `policies.deploy`);
a `run` or `runs` entry may be a sweep directory of `s2r train -m robot=...`, whose run of
this robot is taken. Prints
the per-board table (success with 95% Wilson intervals, speed), writes `report.md`,
`episodes.csv`/`episodes.json`, `summary.json`, PNG plots and `results.json` (`rows`:
one per body × target member × method; `pairwise`: tests between methods; `classes` and
`class_pairwise`: the same per board class, its members pooled) into the run directory.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from robots.errors import UserError
from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import set_values, to_dict
from transfer.evaluate import evaluate
from transfer.methods import Method, unique
from transfer.report import format_classes, format_table, write_report
from transfer.targets import Target

log = logging.getLogger(__name__)


def methods_of(cfg: DictConfig, target: Target) -> list[Method]:
    """The baseline (if asked), every `methods` entry, then every trained run, each a Method."""
    from policies.deploy import POLICY_TARGET, from_run, run_of_robot

    methods = []
    # controller=policy run=DIR: the run is evaluated once, as run=DIR alone evaluates it
    if cfg.baseline and not (cfg.run and cfg.controller.get("_target_") == POLICY_TARGET):
        methods.append(Method.from_controller_config(cfg.controller, cfg.method))
    for name, node in to_dict(cfg.get("methods")).items():
        if not isinstance(node, dict):
            raise UserError(f"methods.{name}: give a controller config, e.g. methods={{{name}:{{_target_:module.Class}}}}")
        methods.append(Method.from_controller_config(node, name))
    robot = str(cfg.robot.name)
    for name, run_dir in to_dict(cfg.runs).items():
        methods.append(from_run(run_of_robot(Path(run_dir), robot), target, name))
    if cfg.run:
        methods.append(from_run(run_of_robot(Path(cfg.run), robot), target))
    return unique(methods)


@hydra_app("eval")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target).with_set(set_values(cfg))
    if cfg.get("torch_threads"):
        import torch

        torch.set_num_threads(cfg.torch_threads)
    methods = methods_of(cfg, target)
    if not methods:
        raise UserError("nothing to evaluate: baseline=false and no methods, run or runs given")
    rows = []
    for method in methods:
        log.info("evaluating %s on %s (%d members x %d episodes)", method.name, target.name, len(target.members),
                 cfg.episodes)
        rows += evaluate(graph, target, method.make_controller, method.name, cfg.episodes, cfg.seed, cfg.nthread)
    report = write_report(rows, out, f"{graph.name} on {target.name}", np.random.default_rng(cfg.seed))
    print(format_table(report["rows"]))
    if report["classes"]:
        print(format_classes(report["classes"], report["class_pairwise"]))
    diverged = sum(bool(r.get("diverged")) for r in rows)
    if diverged:
        print(f"{diverged} of {len(rows)} episodes diverged (counted as failures, left out of speed and distance)")
    return {"robot": graph.name, "target": target.name, "methods": [m.name for m in methods],
            "episodes": cfg.episodes, "set": set_values(cfg),
            "diverged_episodes": diverged, **report}
