"""`s2r eval`: baselines and trained policies on every member of a held-out target.

    s2r eval robot=littledog controller=trot target=littledog_b episodes=20
    s2r eval target=littledog_b run=outputs/train/A              # the policy and the trot
    s2r eval 'runs={dr:outputs/train/A,none:outputs/train/B}' baseline=false
    s2r eval -m hydra/launcher=local robot=hopper,littledog

Every method runs on the same members and the same seeded episodes, so the per-body
table compares them directly. Method names: the baseline's (`trot`, `hop`, `stand`), and
for a policy the key in `runs`, or for `run=DIR` the name of the DR it was trained with
(`dr` unless it was `none`; `adaptive` for a student of `s2r train adapt=...`). Prints
the per-board table (success with 95% Wilson intervals, speed), writes `report.md`,
`episodes.csv`/`episodes.json`, `summary.json`, PNG plots and `results.json` (`rows`:
one per body × target member × method; `pairwise`: tests between methods) into the run
directory.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig

from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import to_dict
from transfer.evaluate import evaluate
from transfer.report import format_table, write_report
from transfer.targets import Target

log = logging.getLogger(__name__)


def policy_methods(cfg: DictConfig) -> dict[str, Path]:
    runs = {k: Path(v) for k, v in to_dict(cfg.runs).items()}
    if cfg.run:
        info = json.loads((Path(cfg.run) / "policy.json").read_text()) if (Path(cfg.run) / "policy.json").is_file() else {}
        dr = info.get("dr", "dr")
        runs["adaptive" if info.get("adapt") else "none" if dr == "none" else "dr"] = Path(cfg.run)
    return runs


def policy_factory(run_dir: Path, target: Target):
    from policies.controller import PolicyController, load_actor
    from transfer.tasks.walk import WalkTask

    actor, info = load_actor(run_dir)
    task = hydra.utils.instantiate(info["task"]) if "_target_" in info["task"] else WalkTask()
    command = (target.command_speed_cm_s / 100.0, 0.0)
    history_len = int(info.get("history_len", 0))
    return lambda graph, model: PolicyController(graph, model, actor, task, command, history_len)


@hydra_app("eval")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target)
    if cfg.get("torch_threads"):
        import torch

        torch.set_num_threads(int(cfg.torch_threads))
    methods = {}
    if cfg.baseline:
        name = cfg.method or cfg.controller._target_.rsplit(".", 1)[-1].removesuffix("Controller").lower()
        methods[name] = lambda g, m: hydra.utils.instantiate(cfg.controller, graph=g, model=m)
    for name, run_dir in policy_methods(cfg).items():
        methods[name] = policy_factory(run_dir, target)
    rows = []
    for name, factory in methods.items():
        log.info("evaluating %s on %s (%d members x %d episodes)", name, target.name, len(target.members), cfg.episodes)
        rows += evaluate(graph, target, factory, name, int(cfg.episodes), int(cfg.seed), cfg.nthread)
    report = write_report(rows, out, f"{graph.name} on {target.name}", np.random.default_rng(int(cfg.seed)))
    print(format_table(report["rows"]))
    diverged = sum(bool(r.get("diverged")) for r in rows)
    if diverged:
        print(f"{diverged} of {len(rows)} episodes diverged (counted as failures, left out of speed and distance)")
    return {"robot": graph.name, "target": target.name, "methods": list(methods), "episodes": int(cfg.episodes),
            "diverged_episodes": diverged, **report}
