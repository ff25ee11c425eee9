"""Every shipped target (configs/target/*.yaml) loads, names its robot, and sets only Params
that exist on that robot with physical values: a typo in a held-out family fails here, not an
hour into an evaluation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from robots.graph import load_robot
from transfer.targets import Target
from transfer.terrain import compile_world

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TARGETS = sorted((CONFIGS / "target").glob("*.yaml"))


@pytest.mark.parametrize("path", TARGETS, ids=[p.stem for p in TARGETS])
def test_a_shipped_target_sets_params_its_robot_has(path):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base=None):  # a target's defaults too
        cfg = compose("eval", overrides=[f"target={path.stem}", f"robot={path.stem.split('_')[0]}"])
    target = Target.from_config(cfg.target)
    assert target.robot is not None, f"{path.name} names no robot"
    graph = load_robot(target.robot)
    models = {}
    for member in target.members:
        key = repr(sorted(member.actuators.items()))
        if key not in models:  # flat ground: the boards are checked by the terrain tests
            models[key] = compile_world(member.robot_variant(graph))
        model = models[key]
        for param, values in member.pset.resolved(model):  # UserError on an unknown or unphysical Param
            assert values.shape[0] == len(param.names)
            assert np.isfinite(values).all()

