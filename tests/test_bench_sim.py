"""`s2r bench sim`: its raw and framework arms simulate the same physics, so the ratio is the framework's cost."""

from __future__ import annotations

import json

import numpy as np
import pytest
from omegaconf import OmegaConf

from robots.graph import load_robot
from transfer.apps.bench_sim import paired
from transfer.cli import main
from transfer.parameter_set import ParameterSet
from transfer.sim import Sim


@pytest.fixture(autouse=True)
def _env(monkeypatch, tmp_path):
    monkeypatch.setenv("S2R_ROBOTS", str(tmp_path / "user_robots"))


def test_raw_and_framework_step_the_same_randomized_physics():
    cfg = OmegaConf.create({"num_envs": 3, "nthread": 1, "seed": 0})
    pset = ParameterSet.from_dict({"joint/.*/frictionloss": 0.05}, name="set")
    sim, raw, plain, targets = paired(cfg, load_robot("littledog"), pset)
    mass = sim.param("body/.*/mass")
    assert np.ptp(mass.read(raw)[:, 0, 0]) > 0, "the environments differ"
    np.testing.assert_array_equal(mass.read(raw), mass.read(sim.batch))
    qpos = raw.bind("qpos")
    for k in range(30):
        sim.step(targets[k % len(targets)])
        raw.bind("ctrl")[:] = targets[k % len(targets)]
        raw.step(nstep=sim.decimation)
    assert np.abs(sim.qpos - plain.bind("qpos")).max() > 1e-3, "the set-points moved the robot"
    np.testing.assert_array_equal(qpos, sim.qpos)


def test_a_tiny_run_writes_both_ratios(tmp_path, capsys):
    main(["bench", "sim", "num_envs=2", "steps=2", "repeats=1", "nthread=1", f"hydra.run.dir={tmp_path}"])
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["ratio"] == pytest.approx(res["framework_env_steps_per_s"] / res["raw_env_steps_per_s"])
    assert res["framework_over_raw_nominal"] == pytest.approx(
        res["framework_env_steps_per_s"] / res["raw_nominal_env_steps_per_s"])
    assert res["control_ratio"] == pytest.approx(res["control_env_steps_per_s"] / res["raw_env_steps_per_s"])
    out = capsys.readouterr().out
    assert "ratio framework/raw" in out and "the bench's own floor" in out


def test_the_arms_take_every_place_in_the_order():
    from transfer.apps.bench_sim import _orders

    arms = ["raw", "framework", "control", "nominal"]
    orders = _orders(arms, 8)
    assert all(sorted(o) == sorted(arms) for o in orders)
    for arm in arms:  # first and last equally often
        assert sum(o[0] == arm for o in orders) == 2 and sum(o[-1] == arm for o in orders) == 2
    follows = {(o[k], o[k + 1]) for o in orders for k in range(len(o) - 1)}
    assert ("framework", "raw") in follows and ("raw", "framework") in follows


@pytest.mark.parametrize("boards", [None, ["rocks", "steps"]])
def test_the_raw_twin_simulates_each_environments_model_from_the_sims_state(boards):
    from transfer.terrain import TerrainSpec

    graph = load_robot("littledog")
    terrain = None if boards is None else [TerrainSpec(kind=k, height_cm=6.0, seed=i) for i, k in enumerate(boards)]
    n = 2
    sim = Sim(graph, num_envs=n, nthread=1, terrain=terrain)
    sim.write("body/.*/mass", sim.nominal("body/.*/mass")[None] * np.array([0.8, 1.3])[:, None, None])
    sim.set_const(np.arange(n))
    rng = np.random.default_rng(0)
    nominal = sim.ctrl.copy()
    for _ in range(10):
        sim.step(nominal + 0.1 * rng.standard_normal(nominal.shape))
    twin = sim.raw_twin()
    np.testing.assert_array_equal(sim.param("body/.*/mass").read(twin), sim.param("body/.*/mass").read(sim.batch))
    for _ in range(20):
        ctrl = nominal + 0.1 * rng.standard_normal(nominal.shape)
        sim.step(ctrl)
        twin.bind("ctrl")[:] = ctrl
        twin.step(nstep=sim.decimation)
    assert np.abs(sim.qpos[0] - sim.qpos[1]).max() > 1e-3, "the environments differ"
    np.testing.assert_allclose(twin.bind("qpos"), sim.qpos, atol=1e-6)
