"""`s2r export run=DIR`: a trained actor as ONNX and TorchScript, with deployment metadata.

    s2r export run=outputs/train/2026-12-12_20-50-00
    # -> DIR/export/policy.onnx, policy.pt, policy_meta.json

Both files map the concatenated `policy` observation (float32, (batch, obs_dim)) to
actions, observation normalization included (rsl_rl's exporters). `policy_meta.json`
says what a deployment needs: joint order (actuator names), PD gains, default pose,
action scale and clip, control rate, and the observation layout (name, slice, units).
ctrl = default_pose + action_scale * clip(action, ±action_clip).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import torch

from policies.controller import deployed_checkpoint, load_actor
from robots.errors import require
from robots.graph import load_robot
from robots.params import resolve
from transfer.height_scan import HeightScan
from transfer.tasks.walk import WalkLayout
from transfer.terrain import compile_world

log = logging.getLogger(__name__)


def observation_layout(nu: int, num_actions: int | None = None, phase: bool = False,
                       scan_points: int = 0) -> list[dict]:
    """(name, start, stop, units) of the walk task's policy observation (`transfer.tasks.walk`)."""
    parts = [("base_angular_velocity", 3, "rad/s, base frame"), ("gravity_direction", 3, "unit, base frame"),
             ("command", 2, "vx m/s, yaw rate rad/s"), ("joint_position_offset", nu, "rad, minus default pose"),
             ("joint_velocity", nu, "rad/s"), ("last_action", nu if num_actions is None else num_actions, "unitless")]
    if phase:
        parts.append(("gait_phase", 2, "sin, cos of the trot prior's phase"))
    if scan_points:
        parts.append(("height_scan", scan_points, "(base z - terrain z - nominal height) / leg length, clipped to +-1, "
                                                  "17 x 11 yaw-aligned grid, heading-major"))
    out, start = [], 0
    for name, width, units in parts:
        out.append({"name": name, "start": start, "stop": start + width, "units": units})
        start += width
    return out


def export(run_dir: Path, out: Path) -> dict:
    require("onnx", "export", "ONNX export")
    actor, info = load_actor(run_dir)
    graph = load_robot(info["robot"])
    model = compile_world(graph, None)
    layout = WalkLayout.from_model(graph, model)
    out.mkdir(parents=True, exist_ok=True)
    onnx_model = actor.as_onnx()  # type: ignore[operator]
    onnx_model.eval()
    torch.onnx.export(onnx_model, onnx_model.get_dummy_inputs(), str(out / "policy.onnx"), export_params=True,
                      opset_version=18, input_names=onnx_model.input_names, output_names=onnx_model.output_names,
                      dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}}, dynamo=False)
    torch.jit.script(actor.as_jit()).save(str(out / "policy.pt"))  # type: ignore[operator]
    names = [model.actuator(i).name for i in range(model.nu)]
    task = info["task"]
    meta = {
        "robot": graph.name, "checkpoint": deployed_checkpoint(run_dir).name,
        "joint_order": names,
        "kp": [float(v[0]) for v in resolve("actuator/.*/kp", model).nominal(model)],
        "kd": [float(v[0]) for v in resolve("actuator/.*/kd", model).nominal(model)],
        "default_pose_rad": layout.nominal_ctrl.tolist(),
        "action_scale_rad": float(task["action_scale"]), "action_clip": float(task["action_clip"]),
        "control_rate_hz": 1.0 / graph.meta.control_dt_s, "pd_rate_hz": 1.0 / graph.meta.timestep_s,
        "observation": observation_layout(model.nu, int(info["num_actions"]), task.get("gait_prior", "trot") == "trot",
                                          HeightScan.of(graph, model).size if task.get("height_scan") else 0),
        "obs_dim": int(info["obs_dims"]["policy"]),
        "inputs": ["obs"], "outputs": ["actions"],
    }
    (out / "policy_meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    return meta
