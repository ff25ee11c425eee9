"""A training run as a Method: its recorded method name and a controller factory for its policy.

    method = from_run("outputs/train/A", target)     # Method("dr", ...) for a dr=wide run
    recorded_method(json.loads(Path("outputs/train/A/policy.json").read_text()))   # 'dr'

A run records its method in `policy.json` when it trains (`method`: `adaptive` for a
student of `s2r train adapt=...`, `sysid` under `dr=from_sysid`, `none` without DR,
`dr` otherwise), so a table's rows are named by what the run was, not by its path.
"""

from __future__ import annotations

from pathlib import Path

from transfer.methods import Method
from transfer.targets import Target

DR_METHODS = {"none": "none", "from_sysid": "sysid"}
"""DR config name -> method name where it is not `dr`."""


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
    from policies.controller import PolicyController, load_actor

    actor, info = load_actor(Path(run_dir))
    task = task_of(info)
    command = (target.command_speed_cm_s / 100.0, 0.0)
    history_len = int(info.get("history_len", 0))
    return Method(name or recorded_method(info),
                  lambda graph, model: PolicyController(graph, model, actor, task, command, history_len))
