"""Methods: a new transfer method is one module and one config, and shows up as a row of `s2r eval`."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from policies.deploy import recorded_method
from robots.errors import UserError
from transfer.methods import Method, unique

TOY = '''
import numpy as np


class ToyController:
    """Holds the actuators at zero: a method as small as one can be."""

    def __init__(self, graph, model, gain=1.0):
        self.nu = model.nu

    def __call__(self, time_s, qpos, qvel):
        return np.zeros((len(qpos), self.nu))
'''


@pytest.mark.slow
def test_a_toy_method_in_a_module_of_its_own_is_a_row_of_the_eval_table(tmp_path):
    (tmp_path / "toy_method.py").write_text(TOY)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    run = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "transfer.cli", "eval", "robot=hopper", "controller=hop",
                          "target=hopper_b", "episodes=1", "target.duration_s=1.0", "nthread=1",
                          "methods={toy:{_target_:toy_method.ToyController,gain:2.0}}", f"hydra.run.dir={run}"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    results = json.loads((run / "results.json").read_text())
    assert results["methods"] == ["hop", "toy"]
    assert {r["method"] for r in results["rows"]} == {"hop", "toy"}
    assert "toy" in res.stdout  # the printed per-board table has its column


def test_method_names_come_from_the_config_or_the_class():
    assert Method.from_controller_config({"_target_": "transfer.controllers.hop.HopController"}).name == "hop"
    assert Method.from_controller_config({"_target_": "a.B"}, name="mine").name == "mine"
    crawl = "transfer.controllers.terrain_crawl.TerrainCrawlController"
    assert Method.from_controller_config({"_target_": crawl}).name == "terraincrawl"
    assert Method.from_controller_config({"_target_": crawl, "blind": True}).name == "crawl"
    with pytest.raises(UserError, match="needs _target_"):
        Method.from_controller_config({"gain": 1.0}, name="x")
    with pytest.raises(UserError, match="two methods are named 'a'"):
        unique([Method("a", lambda g, m: None), Method("a", lambda g, m: None)])


@pytest.mark.parametrize("info,name", [
    ({"method": "sysid", "dr": "wide"}, "sysid"), ({"dr": "none"}, "none"), ({"dr": "from_sysid"}, "sysid"),
    ({"dr": "wide", "adapt": {"method": "rma"}}, "adaptive"), ({"dr": "wide"}, "dr"),
    ({"dr": "perceptive"}, "dr"), ({"dr": "perceptive_sysid"}, "sysid"),
])
def test_a_run_is_named_by_the_method_it_recorded(info, name):
    assert recorded_method(info) == name


def test_a_sweep_directory_gives_each_robot_its_run(tmp_path):
    import json

    from policies.deploy import run_of_robot
    from robots.errors import UserError

    for k, robot in enumerate(["solo12", "go1"]):
        (tmp_path / f"{k}_robot-{robot}").mkdir()
        (tmp_path / f"{k}_robot-{robot}" / "policy.json").write_text(json.dumps({"robot": robot}))
    assert run_of_robot(tmp_path, "go1") == tmp_path / "1_robot-go1"
    assert run_of_robot(tmp_path / "0_robot-solo12", "solo12") == tmp_path / "0_robot-solo12"
    with pytest.raises(UserError, match="no run of laikago in this sweep"):
        run_of_robot(tmp_path, "laikago")
    with pytest.raises(UserError, match="trained solo12, not go1"):
        run_of_robot(tmp_path / "0_robot-solo12", "go1")
