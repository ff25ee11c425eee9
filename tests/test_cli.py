"""The `s2r` command, run as a user runs it (a subprocess in a scratch directory): robot
list/show/check, `s2r run` outputs, and one-line errors without tracebacks."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from robots.graph import load_robot


def s2r(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """`s2r args` in cwd, with an empty user robot directory; never raises."""
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots")}
    return subprocess.run(
        [sys.executable, "-m", "transfer.cli", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=120,
    )


def test_robot_list_shows_the_shipped_robots(tmp_path):
    r = s2r("robot", "list", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    names = {line.split()[0] for line in r.stdout.splitlines() if line.strip()}
    assert {"hopper", "littledog"} <= names
    assert "BROKEN" not in r.stdout


def test_robot_show_json_has_params_with_model_values(tmp_path):
    r = s2r("robot", "show", "littledog", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    model = load_robot("littledog").compile()
    params = out["params"]
    assert params["joint/FL_knee/damping"] == model.dof_damping[model.joint("FL_knee").dofadr[0]] == 0.01
    assert params["body/trunk/mass"] == model.body("trunk").mass[0] == 2.0
    assert params["actuator/FL_knee/torque_limit"] == model.actuator("FL_knee").forcerange[1] == 1.02
    assert params["option/gravity"] == model.opt.gravity.tolist()
    assert out["feet"] == ["FL_foot", "FR_foot", "HL_foot", "HR_foot"]
    assert sum(b["mass"] for b in out["bodies"]) == pytest.approx(model.body_mass.sum())


def test_robot_check_hopper_passes(tmp_path):
    r = s2r("robot", "check", "hopper", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "hopper: ok" in r.stdout and "FAIL" not in r.stdout


def test_run_hopper_writes_config_and_results(tmp_path):
    run_dir = tmp_path / "run"
    r = s2r("run", "robot=hopper", "controller=hop", "duration_s=0.5", "video=false",
            f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert config["robot"]["name"] == "hopper" and config["duration_s"] == 0.5
    results = json.loads((run_dir / "results.json").read_text())
    assert results["robot"] == "hopper" and results["falls"] == 0
    # the x servo tracks a set-point drifting at 1.5 m/s, from rest
    drift_cm_s = 100 * config["controller"]["drift_m_s"]
    assert math.isfinite(results["speed_cm_s"]) and 0.6 * drift_cm_s < results["speed_cm_s"] <= 1.05 * drift_cm_s
    assert not (tmp_path / "outputs").exists()
    from importlib.metadata import version

    prov = json.loads((run_dir / "provenance.json").read_text())
    assert prov["packages"]["mujoco"] == version("mujoco") and prov["packages"]["rsl-rl-lib"] == version("rsl-rl-lib")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parents[1], capture_output=True, text=True)
    if head.returncode == 0:  # a git checkout: the run names the commit it ran
        assert prov["revision"]["commit"] == head.stdout.strip()


RUN = ["run", "robot=hopper", "duration_s=0.1", "video=false"]


@pytest.mark.parametrize(
    "args, fragments",
    [
        (["robot", "show", "ldog"], ["unknown robot 'ldog'", "did you mean 'littledog'", "hopper, littledog"]),
        (["robot", "check", "ldog"], ["unknown robot 'ldog'", "did you mean 'littledog'"]),
        (["run", "robot=ldog"], ["robot=ldog", "did you mean 'littledog'", "choices: hopper, littledog"]),
        (["run", "robot=hopper", "terrain=rouhg"], ["terrain=rouhg", "did you mean 'rough'"]),
        ([*RUN, "set={body/bdy/mass:2}"], ["'body/bdy/mass'", "no body matches 'bdy'", "did you mean 'body'"]),
        ([*RUN, "set={body/body/mas:2}"], ["no attribute 'mas'", "did you mean 'mass'"]),
        ([*RUN, "set={bdy/body/mass:2}"], ["unknown kind 'bdy'", "did you mean 'body'"]),
        ([*RUN, "set={body/body/damping:2}"], ["body has no attribute 'damping'", "mass, com, inertia"]),
        ([*RUN, "set={actuator/z/kp:2}"], ["actuator 'z' is not a servo"]),
        ([*RUN, "set={body/body/mass:'*abc'}"], ["'*abc' is not a number"]),
        (["robot", "check", "BROKEN"], ["bad.xml", "cannot parse the model file"]),
        (["robot", "show", "TYPO"], ["unknown key 'fet'", "did you mean 'feet'"]),
    ],
)
def test_bad_input_is_one_line_without_traceback(args, fragments, tmp_path, broken_robot, make_robot):
    typo = make_robot("typo", "<mujoco/>", "name: typo\nmodel: model.xml\nfet: [a]\n")
    where = {"BROKEN": str(broken_robot), "TYPO": str(typo)}
    args = [where.get(a, a) for a in args]
    if args[0] == "run":
        args.append(f"hydra.run.dir={tmp_path / 'run'}")
    r = s2r(*args, cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_help_lists_every_registered_command_and_each_resolves_to_an_app(tmp_path):
    import importlib

    from transfer.cli import APPS, UTILITIES

    r = s2r("--help", cwd=tmp_path)
    assert r.returncode == 0
    listed = {line[2:].split("  ")[0].strip() for line in r.stdout.splitlines() if line.startswith("  ")}
    assert listed == {" ".join(w) for w in APPS} | set(UTILITIES)
    for words, (module, _) in APPS.items():
        assert callable(importlib.import_module(module).main), words
    for name, (module, _) in UTILITIES.items():
        assert callable(importlib.import_module(module).main), name


def test_hydra_flags_after_the_overrides_still_work(tmp_path):
    """`--cfg job` prints the composed config, with the user search path added before the flag."""
    res = s2r("run", "robot=hopper", "duration_s=0.5", "--cfg", "job", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    cfg = yaml.safe_load(res.stdout)
    assert cfg["robot"]["name"] == "hopper" and cfg["duration_s"] == 0.5
    assert not (tmp_path / "outputs").exists()  # printed, not run


@pytest.mark.slow
def test_a_multirun_flag_before_the_overrides_still_sweeps(tmp_path):
    res = s2r("run", "-m", "robot=hopper", "duration_s=0.2,0.3", "video=false", "hydra/launcher=basic",
              f"hydra.sweep.dir={tmp_path / 'sweep'}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(list((tmp_path / "sweep").glob("*/results.json"))) == 2
