"""`s2r bench sim peer=gymnasium`: the peers simulate what the framework does, and the run records them."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from robots.graph import NOMINAL_KEY, load_robot
from transfer.cli import main
from transfer.sim import Sim
from transfer.terrain import compile_world

pytest.importorskip("gymnasium")
TINY = ["num_envs=2", "steps=2", "repeats=1", "nthread=1"]


@pytest.fixture(autouse=True)
def _env(monkeypatch, tmp_path):
    monkeypatch.setenv("S2R_ROBOTS", str(tmp_path / "user_robots"))


def test_the_peers_reproduce_the_framework_physics_for_the_same_controls():
    from transfer.gym_peer import vector_envs

    graph = load_robot("littledog")
    model = compile_world(graph, None)  # compiled apart from the Sim's, as the app's peers are
    sync, asynchronous = vector_envs(model, 2, graph.meta.control_decimation, model.key(NOMINAL_KEY).id)
    try:
        sim = Sim(graph, num_envs=2, nthread=1)
        rng = np.random.default_rng(0)
        nominal, start = sim.ctrl.copy(), sim.qpos.copy()
        for _ in range(40):  # 0.4 s: the robot settles onto the floor, its feet in contact
            ctrl = nominal + 0.1 * rng.standard_normal(nominal.shape)
            sim.step(ctrl)
            obs_sync, obs_async = sync.step(ctrl)[0], asynchronous.step(ctrl)[0]
        expected = np.concatenate([sim.qpos, sim.qvel], axis=1)
        assert np.abs(sim.qpos - start).max() > 1e-3, "the controls moved the robot"
        # one mj_step loop either way (Batch.step's threads, mj_step(nstep) here): bit for bit
        np.testing.assert_array_equal(obs_sync, expected)
        np.testing.assert_array_equal(obs_async, expected)
    finally:
        sync.close(), asynchronous.close()


def test_a_tiny_peer_run_writes_the_peer_keys(tmp_path, capsys):
    main(["bench", "sim", *TINY, "peer=gymnasium", "peer_num_envs=2", f"hydra.run.dir={tmp_path}"])
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["peer"] == "gymnasium" and res["peer_num_envs"] == 2
    for key in ("peer_framework_env_steps_s", "peer_sync_env_steps_s", "peer_async_env_steps_s"):
        assert res[key] > 0, key
    assert res["framework_over_sync"] == pytest.approx(res["peer_framework_env_steps_s"] / res["peer_sync_env_steps_s"])
    assert res["framework_over_async"] == pytest.approx(res["peer_framework_env_steps_s"] / res["peer_async_env_steps_s"])
    assert "framework/async" in capsys.readouterr().out


def test_without_the_extra_one_line_names_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # `import gymnasium` raises ModuleNotFoundError
    monkeypatch.delitem(sys.modules, "transfer.gym_peer", raising=False)
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "sim", *TINY, "peer=gymnasium", f"hydra.run.dir={tmp_path}"])
    assert exit_.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'sim2real-transfer[bench]'" in err[0], err


def test_a_misspelt_peer_is_named_with_a_close_match(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["bench", "sim", *TINY, "peer=gymnasim", f"hydra.run.dir={tmp_path}"])
    err = capsys.readouterr().err
    assert "peer=gymnasim: no such peer" in err and "did you mean 'gymnasium'" in err, err
