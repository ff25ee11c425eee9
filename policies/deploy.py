"""A training run as a Method: its recorded method name and a controller factory for its policy.

    method = from_run("outputs/train/A", target)     # Method("dr", ...) for a dr=wide run
    recorded_method(json.loads(Path("outputs/train/A/policy.json").read_text()))   # 'dr'
    run_of_robot("multirun/train/S", "go1")          # the go1 run of a sweep `s2r train -m robot=...`
    policy(graph, model, run="outputs/train/A")      # its controller (configs/controller/policy.yaml)

A run records its method in `policy.json` when it trains (`method`: `adaptive` for a
student of `s2r train adapt=...`, `sysid` under `dr=from_sysid`, `none` without DR,
`dr` otherwise), so a table's rows are named by what the run was, not by its path.
"""

from __future__ import annotations

import json
from pathlib import Path

from robots.errors import UserError
from transfer.methods import Method
from transfer.targets import Target

DR_METHODS = {"none": "none", "from_sysid": "sysid", "perceptive_sysid": "sysid"}
"""DR config name -> method name where it is not `dr`."""
POLICY_TARGET = "policies.deploy.policy"
"""The `_target_` of configs/controller/policy.yaml."""


def recorded_method(info: dict) -> str:
    """The method a run's policy.json records (runs without the key: from their DR and adapt entries)."""
    if info.get("method"):
        return str(info["method"])
    if info.get("adapt"):
        return "adaptive"
    return DR_METHODS.get(str(info.get("dr", "dr")), "dr")


def task_of(info: dict):
    """The walk task a run trained on, from its policy.json (the default task where it records none)."""
    import hydra

    from transfer.tasks.walk import WalkTask

    return hydra.utils.instantiate(info["task"]) if "_target_" in info.get("task", {}) else WalkTask()


def from_run(run_dir: Path, target: Target, name: str | None = None) -> Method:
    """The deployed policy of a run (best.pt, else the newest checkpoint) at the target's command speed."""
    info, make = _deployed(Path(run_dir), target.command_speed_cm_s)
    return Method(name or recorded_method(info), make)


def policy(graph, model, run: str | Path | None = None, command_speed_cm_s: float = 10.0):
    """A run's deployed policy as a controller, `(time, qpos, qvel) -> set-points`: `controller=policy run=DIR`.

    configs/controller/policy.yaml builds it for every app that takes a controller; run may
    be a sweep of `s2r train -m robot=...` (its run of graph's robot is taken).

    Raises:
        UserError: no run given, no such directory, not a run (of this robot).
    """
    if run is None or not str(run).strip():
        raise UserError("controller=policy needs run=DIR: the run directory of `s2r train` (outputs/train/<dir>)")
    path = Path(str(run))
    if not path.is_dir():
        raise UserError(f"run={run}: no such directory; give the run directory of `s2r train` (outputs/train/<dir>)")
    _, make = _deployed(run_of_robot(path, graph.name), command_speed_cm_s)
    return make(graph, model)


def _deployed(run_dir: Path, command_speed_cm_s: float):
    """(the run's policy.json, a (graph, model) -> PolicyController factory at that forward speed)."""
    from policies.controller import PolicyController, load_actor

    actor, info = load_actor(run_dir)
    task = task_of(info)
    command = (float(command_speed_cm_s) / 100.0, 0.0)
    history_len = int(info.get("history_len", 0))
    return info, lambda graph, model: PolicyController(graph, model, actor, task, command, history_len)


def run_of_robot(path: Path, robot: str) -> Path:
    """path if it is a run of robot; in a sweep directory, the one run under it that trained robot.

    A one-line UserError for a run of another robot, or a sweep with none (or several) for robot.
    """
    path = Path(path)
    if (path / "policy.json").is_file():
        trained = json.loads((path / "policy.json").read_text()).get("robot")
        if trained not in (None, robot):
            raise UserError(f"run={path} trained {trained}, not {robot}: pass robot={trained} or that robot's run")
        return path
    found = {p.parent: json.loads(p.read_text()).get("robot") for p in sorted(path.glob("*/policy.json"))}
    mine = [run for run, r in found.items() if r == robot]
    if len(mine) == 1:
        return mine[0]
    if not found:
        raise UserError(f"run={path}: no policy.json there or in its subdirectories; give a run of s2r train")
    if not mine:
        raise UserError(f"run={path}: no run of {robot} in this sweep (robots: {', '.join(sorted(map(str, found.values())))})")
    raise UserError(f"run={path}: {len(mine)} runs of {robot} ({', '.join(p.name for p in mine)}); name one")
