"""Every shipped demo checkpoint deploys on the code as it is: its actor loads, its task builds, it walks."""

from pathlib import Path

import numpy as np
import pytest

from policies.deploy import from_run
from robots.graph import load_robot
from transfer.episodes import run_episode
from transfer.sim import Sim
from transfer.targets import Target
from transfer.terrain import TerrainSpec

SHIPPED = Path(__file__).resolve().parents[1] / "checkpoints" / "demo" / "littledog"
METHODS = sorted(p.name for p in SHIPPED.iterdir() if (p / "policy.json").is_file())


def test_the_demo_ships_every_method_it_evaluates():
    import yaml

    demo = yaml.safe_load((Path(__file__).resolve().parents[1] / "configs" / "demo.yaml").read_text())
    assert sorted(demo["methods"]) == METHODS


@pytest.mark.parametrize("method", METHODS)
def test_a_shipped_policy_walks_forward_on_a_step_board(method):
    graph = load_robot("littledog")
    target = Target.from_config({"name": "t", "robot": "littledog", "duration_s": 2.0, "members": {"m": {}}})
    deployed = from_run(SHIPPED / method, target, method)
    assert deployed.name == method
    board = TerrainSpec(kind="steps", height_cm=4.0, seed=0)
    sim = Sim(graph, 1, terrain=[board], seed=0, nthread=1)
    controller = deployed.make_controller(graph, sim.model)
    ep = run_episode(sim, controller, 1.5)
    assert not ep.diverged.any() and (ep.up_z > 0.5).all()
    progress = ep.base_pos[-1, :, 0] - ep.base_pos[0, :, 0]
    assert np.all(progress > 0.03), f"{method} moved {progress} m in 1.5 s"
    if method == "perceptive":  # it reads the board: its observation holds the height scan
        assert controller.task.height_scan and controller._sim is sim
