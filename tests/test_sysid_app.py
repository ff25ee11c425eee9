"""`s2r sysid` as a user runs it: an MCAP log in, results.json / identified.yaml / a DR out.

The log is the two-link arm (a user robot, tests/test_sysid_support.py) recorded in
process and written with transfer.logs; the accuracy checks are tests/test_sysid.py's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_sysid_support import ARM_TRUTH, record_arm, record_littledog, sensor_noise, write_arm

from robots.graph import load_robot
from transfer.logs import LogWriter
from transfer.rollouts import Episode


def write_log(path: Path, episodes: list[Episode], drop: tuple[str, ...] = ()) -> Path:
    with LogWriter(path, float_dtype=np.float64, view_hz=0.0) as writer:
        for ep in episodes:
            i = writer.begin_episode(ep.meta, {"test": True})
            writer.append(i, {k: v for k, v in ep.signals.items() if k not in drop})
            writer.end_episode(i)
    return path


def s2r(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "robots")}
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("sysid_app")
    arm = load_robot(write_arm(root / "robots"))
    write_log(root / "arm.mcap", [record_arm(arm, ARM_TRUTH, 4.0, sensor_noise(1e-3, 2e-2))])
    write_log(root / "noforce.mcap", [record_arm(arm, ARM_TRUTH, 1.0, sensor_noise())], drop=("actuator_force",))
    write_log(root / "dog.mcap", [record_littledog({}, 1.0, sensor_noise())])
    return root


@pytest.mark.slow
def test_sysid_writes_results_identified_yaml_and_a_dr(work):
    params = "[joint/.*/damping,joint/.*/armature,actuator/.*/kp,body/fore/mass,actuator/.*/delay]"
    run = s2r("sysid", "robot=arm2", "logs=[arm.mcap]", f"params={params}", "method=all", "max_windows=6",
              "rounds=2", f"hydra.run.dir={work / 'run'}", cwd=work)
    assert run.returncode == 0, run.stderr
    assert "arm2: 5 Param(s) from" in run.stdout and "actuator/.*/kp" in run.stdout
    res = json.loads((work / "run" / "results.json").read_text())
    assert res["runtime_s"] > 0
    assert set(res["params"]) == set(ARM_TRUTH)
    for address, p in res["params"].items():
        assert {"estimate", "ci", "identifiable", "truth"} <= set(p)
        assert p["truth"] == pytest.approx(ARM_TRUTH[address])
        assert len(p["ci"]) == 2 and p["ci"][0] <= p["estimate"] <= p["ci"][1]
    assert res["params"]["actuator/.*/kp"]["identifiable"]
    assert abs(res["params"]["actuator/.*/kp"]["estimate"] / 17.0 - 1) < 0.05
    assert "regressor" in res["report"]  # method=all: the arm is fixed-base with torques logged
    ident = yaml.safe_load((work / "run" / "identified.yaml").read_text())
    assert ident["robot"] == "arm2" and set(ident["params"]) == set(ARM_TRUTH)
    dr = yaml.safe_load((work / "run" / "dr.yaml").read_text())
    assert dr["actuator_kp"]["_target_"] == "transfer.dr.ParamTerm" and dr["actuator_kp"]["param"] == "actuator/.*/kp"
    assert (work / "run" / "sysid_report" / "report.html").is_file()


@pytest.mark.parametrize("args, message", [
    (["logs=[dog.mcap]", "params=[actuator/.*/kp]"], "a log of littledog, not arm2"),
    (["logs=[arm.mcap]", "params=[joint/.*_knee/damping]"], "Param 'joint/.*_knee/damping': no joint matches"),
    (["logs=[noforce.mcap]", "params=[joint/.*/armature]", "method=regressor"], "has no"),
    (["logs=[missing.mcap]", "params=[actuator/.*/kp]"], "logs[0]=missing.mcap: no such file"),
    (["logs=[arm.mcap]", "params=[geom/fore_geom/friction]"], "cannot be informed by these logs"),
    (["logs=[arm.mcap]", "params=[actuator/.*/kp]", "method=fancy"], "method=fancy: unknown"),
])
def test_bad_input_is_one_line(work, args, message):
    run = s2r("sysid", "robot=arm2", *args, f"hydra.run.dir={work / 'bad'}", cwd=work)
    assert run.returncode == 1
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("s2r: error: ") and message in lines[0], run.stderr
