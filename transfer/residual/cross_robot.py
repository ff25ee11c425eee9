"""One body-graph residual, two quadrupeds: LittleDog (12 joints) → Solo-8 (8 joints).

    results = cross_robot_study(out_dir, graph_model="outputs/residual_fit/x/residual.pt")
    results["transfer"]["reduction_pct"], results["own_graph"]["reduction_pct"]

Solo-8 comes from example-robot-data (`solo.urdf`, imported by `robots.importer` into
`out/robots`), with LittleDog-class servos in place of the importer's placeholder limits
(`SOLO_SERVO`: other gains and torque limit than LittleDog's, so only the dimensionless
features line up). Its target is the same kind of effect as littledog_actuators'
`dcmotor_friction`: DC motors with their torque–speed line and 0.03 N·m extra joint
friction. The study records Solo-8 excitation logs (train and held out, as
`transfer.residual.demo` does for LittleDog) and scores on the held-out ones:

- `transfer`: the LittleDog-trained body-graph model, run unchanged;
- `own_graph`, `own_mlp`: models of each kind fitted on Solo-8's own training logs, the
  reference for how much accuracy crossing bodies costs.

Raises UserError when example-robot-data is not installed.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import yaml

from robots.errors import UserError
from robots.graph import BodyGraph, load_robot
from transfer.residual.model import ResidualModel
from transfer.targets import Target

log = logging.getLogger(__name__)

SOLO_SERVO = {"joints": ".*", "kind": "pd", "kp": 20.0, "kd": 0.33, "torque_limit_nm": 2.7,
              "velocity_limit_rad_s": 20.0, "armature": 5e-4, "damping": 0.01}
SOLO_TARGET = {"name": "solo8_actuators", "robot": None, "duration_s": 10.0,
               "members": {"dcmotor_friction": {"actuators": {"kind": "dcmotor", "frictionloss": 0.03}}}}


def solo8(dest: Path) -> BodyGraph:
    """Solo-8 from example-robot-data with `SOLO_SERVO` actuators, imported under dest."""
    from robots.import_fixes import example_robot_data_dir
    from robots.importer import import_robot

    erd = example_robot_data_dir()
    source = erd / "robots" / "solo_description" / "robots" / "solo.urdf" if erd else None
    if source is None or not source.is_file():
        raise UserError("the cross-robot study needs example-robot-data (solo.urdf): install the 'robots' extra")
    folder = import_robot(source, "solo8", dest_root=Path(dest), overwrite=True)
    meta = yaml.safe_load((folder / "robot.yaml").read_text())
    meta["actuators"] = [SOLO_SERVO]
    (folder / "robot.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return load_robot(folder / "robot.yaml")


def cross_robot_study(out: Path, graph_model: str | Path, train_episodes: int = 8, heldout_episodes: int = 4,
                      duration_s: float = 10.0, steps: int = 1500, nthread: int | None = 1) -> dict:
    """Score the transferred and the Solo-8-fitted models (see module docstring)."""
    from transfer.residual.demo import record_logs
    from transfer.residual.fit import TrainConfig
    from transfer.residual.pipeline import FitSettings, evaluate_from_logs, fit_from_logs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    robot = solo8(out / "robots")
    target = Target.from_config(SOLO_TARGET)
    train = record_logs(out / "solo8_train.mcap", robot, target, "dcmotor_friction", train_episodes, duration_s, 0, nthread)
    heldout = record_logs(out / "solo8_heldout.mcap", robot, target, "dcmotor_friction", heldout_episodes, duration_s, 1,
                          nthread)
    transferred = ResidualModel.load(graph_model)
    if transferred.kind != "graph":
        raise UserError(f"{graph_model}: a {transferred.kind} residual; only kind=graph runs on another body")
    results: dict[str, Any] = {"robot": robot.name, "joints": len(robot.actuated_joints), "trained_on": transferred.config.get("robot"),
               "transfer": evaluate_from_logs(robot, transferred, [heldout], nthread=nthread)}
    for kind in ("graph", "mlp"):
        settings = FitSettings(kind=kind, train=TrainConfig(steps=steps, batch=128 if kind == "graph" else 256),
                               nthread=nthread)
        model, _ = fit_from_logs(robot, [train], settings)
        model.save(out / f"solo8_{kind}.pt")
        results[f"own_{kind}"] = evaluate_from_logs(robot, model, [heldout], nthread=nthread)
    for key in ("transfer", "own_graph", "own_mlp"):
        r = results[key]
        log.info("%s: one-step %s, open loop 1 s %s", key, r["one_step_error"], r["open_loop_error_1s"])
    results["seconds"] = time.perf_counter() - start
    return results
