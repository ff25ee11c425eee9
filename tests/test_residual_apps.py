"""`s2r residual fit` and `s2r residual eval` as a user runs them, on a few seconds of logs.

The logs are LittleDog excitation under littledog_actuators/dcmotor_friction (recorded in
process, as `s2r rollout controller=excite` does); the fit is tiny, so only the plumbing
and the results' shape are checked here (the accuracy is tests/test_residual.py's job).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robots.graph import load_robot
from transfer.residual.demo import record_logs
from transfer.targets import Target

TARGET_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "target" / "littledog_actuators.yaml"


def load_target(path: Path) -> Target:
    from omegaconf import OmegaConf

    return Target.from_config(OmegaConf.load(path))


def s2r(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots")}
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_fit_then_eval_writes_model_diagnostics_results_and_plots(tmp_path):
    graph, target = load_robot("littledog"), load_target(TARGET_CONFIG)
    train = record_logs(tmp_path / "train.mcap", graph, target, "dcmotor_friction", 3, 1.5, seed=0)
    heldout = record_logs(tmp_path / "heldout.mcap", graph, target, "dcmotor_friction", 1, 1.6, seed=1)
    fit = s2r("residual", "fit", "robot=littledog", f"logs=[{train}]", "train.steps=40", "net.members=2",
              "net.hidden=[16]", f"out={tmp_path / 'residual.pt'}", f"hydra.run.dir={tmp_path / 'fit'}", cwd=tmp_path)
    assert fit.returncode == 0, fit.stderr
    assert "mlp residual from" in fit.stdout and (tmp_path / "residual.pt").is_file()
    diag = json.loads((tmp_path / "fit" / "diagnostics.json").read_text())
    assert diag["episodes"] == {"train": 2, "val": 1} and diag["training"]["history"]
    ev = s2r("residual", "eval", f"model={tmp_path / 'residual.pt'}", f"logs=[{heldout}]", "stride_s=0.5",
             f"hydra.run.dir={tmp_path / 'eval'}", cwd=tmp_path)
    assert ev.returncode == 0, ev.stderr
    assert "residual vs nominal" in ev.stdout
    res = json.loads((tmp_path / "eval" / "results.json").read_text())
    for key in ("one_step_error", "open_loop_error_1s"):
        assert set(res[key]) == {"nominal", "residual", "persistence"}
        assert all(v > 0 for v in res[key].values())
    nominal = res["methods"]["nominal"]
    assert nominal["one_step"]["contact"]["FL_foot"]["stance"]["transitions"] > 0
    assert set(nominal["one_step"]["per_joint_vel_rad_s"]) >= {"FL_knee", "HR_hip_abd"}
    assert "trunk" in nominal["open_loop"]["per_body_pos_m_end"]
    assert {Path(p).name for p in res["plots"]} == {"open_loop.png", "per_joint.png", "contact.png", "per_body.png"}
