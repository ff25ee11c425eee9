"""transfer.residual: physics-truth tests of the residual model, its labels, gate and hook.

A zero residual leaves the simulation bit-identical (Sim and the training env); far off
the training data the gated model is physics, bit for bit; a synthetic residual torque
of known form is recovered by the labels and by the fitted model; the body-graph model
trained on LittleDog (12 joints) runs unchanged on robots with other joint counts; files
load with weights_only=True. Data are a few seconds of LittleDog excitation, in memory.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robots.errors import UserError
from transfer.excitation import ExcitationController
from transfer.residual.data import ReplaySetup, Transitions
from transfer.residual.features import JointLayout
from transfer.residual.fit import TrainConfig, fit_residual
from transfer.residual.hook import ResidualHook
from transfer.residual.labels import label_transitions
from transfer.residual.model import ResidualModel
from transfer.residual.replay import one_step
from transfer.rollouts import Episode, EpisodeMeta
from transfer.sim import Sim

torch.set_num_threads(1)


def known_residual(layout: JointLayout, qvel: np.ndarray) -> np.ndarray:
    """The synthetic Δ: extra viscous and smoothed dry friction on every joint [N·m]."""
    qd = qvel[:, layout.dof]
    return -0.05 * qd - 0.03 * np.tanh(qd / 0.2)


def excite(graph, envs: int, steps: int, seed: int, hooks=()) -> list[Episode]:
    """Episodes of the standing multisine on graph, one per environment, every control step."""
    sim = Sim(graph, envs, nthread=1, seed=seed, step_hooks=hooks)
    exc = ExcitationController(graph, sim.model, amplitude_rad=0.08, seed=seed)
    rows: dict[str, list] = {k: [] for k in ("time", "qpos", "qvel", "ctrl")}
    for _ in range(steps):
        ctrl = exc(sim.time, sim.qpos, sim.qvel)
        for k, v in (("time", sim.time), ("qpos", sim.qpos), ("qvel", sim.qvel), ("ctrl", ctrl)):
            rows[k].append(np.array(v))
        sim.step(ctrl)
    meta = EpisodeMeta(robot=graph.name, feet=tuple(graph.meta.feet), control_dt_s=sim.dt)
    return [Episode(meta, {k: np.stack(v)[:, e] for k, v in rows.items()}) for e in range(envs)]


def synthetic_hook(layout_of):
    def hook(sim, rng):
        sim.qfrc_applied[:, layout_of(sim).dof] = known_residual(layout_of(sim), sim.qvel)
    return hook


@pytest.fixture(scope="module")
def data(littledog):
    """Target episodes (nominal + the known residual), labelled: train, a validation episode, test."""
    layout = JointLayout.from_model(littledog, Sim(littledog, 1, nthread=1).model)
    hook = synthetic_hook(lambda sim: layout)
    episodes = excite(littledog, 4, 250, seed=0, hooks=[hook])
    train, val = Transitions.from_episodes(episodes[:3]), Transitions.from_episodes(episodes[3:])
    test = Transitions.from_episodes(excite(littledog, 2, 150, seed=1, hooks=[hook]))
    setup = ReplaySetup(littledog)
    tau, fit = label_transitions(setup, layout, train, refine=1, newton=2)
    val_tau, _ = label_transitions(setup, layout, val, refine=1, newton=2)
    return {"layout": layout, "setup": setup, "train": train, "val": val, "test": test, "tau": tau, "fit": fit,
            "val_tau": val_tau}


def fitted(kind: str, data, steps: int = 400) -> ResidualModel:
    model = ResidualModel.build(kind, data["layout"].names, hidden=(32, 32), members=3, robot="littledog")
    fit_residual(model, data["layout"], data["train"], data["tau"], data["val"], data["val_tau"],
                 TrainConfig(steps=steps, batch=128, eval_every=100))
    return model


def test_zero_residual_leaves_the_simulation_bit_identical(littledog):
    model = ResidualModel.build("graph", [], members=2).zero()
    plain, augmented = Sim(littledog, 3, nthread=1, seed=4), Sim(littledog, 3, nthread=1, seed=4,
                                                                  step_hooks=[ResidualHook(model)])
    exc = ExcitationController(littledog, plain.model, amplitude_rad=0.1)
    for _ in range(40):
        plain.step(exc(plain.time, plain.qpos, plain.qvel))
        augmented.step(exc(augmented.time, augmented.qpos, augmented.qvel))
    assert np.array_equal(plain.qpos, augmented.qpos) and np.array_equal(plain.qvel, augmented.qvel)
    assert not np.signbit(augmented.qfrc_applied).any()  # +0.0 written, MuJoCo's default


def test_zero_residual_leaves_the_training_env_bit_identical(littledog, tmp_path):
    from transfer.env import LocomotionEnv
    from transfer.tasks.walk import WalkTask

    path = ResidualModel.build("mlp", JointLayout.from_model(littledog, littledog.compile()).names,
                               members=2).zero().save(tmp_path / "zero.pt")
    from transfer.residual.hook import residual_hook

    envs = [LocomotionEnv(littledog, WalkTask(), 2, seed=1, nthread=1, step_hooks=h)
            for h in ((), (residual_hook(str(path)),))]
    actions = torch.as_tensor(np.random.default_rng(0).uniform(-1, 1, (10, 2, envs[0].num_actions)), dtype=torch.float32)
    for a in actions:
        outs = [env.step(a) for env in envs]
    assert torch.equal(outs[0][0]["policy"], outs[1][0]["policy"]) and torch.equal(outs[0][1], outs[1][1])
    assert np.array_equal(envs[0].sim.qpos, envs[1].sim.qpos)


@pytest.mark.slow
def test_labels_recover_a_known_residual_torque(data):
    truth = known_residual(data["layout"], data["train"].qvel)
    err = np.abs(data["tau"] - truth)
    assert np.isfinite(data["tau"]).all()
    assert np.median(err) < 1e-6 and err.mean() < 0.03 * np.abs(truth).mean(), (err.mean(), np.abs(truth).mean())
    assert np.nanmean(data["fit"]) < 1e-3  # the labelled replay reproduces the logged velocities


# from 750 transitions: the MLP has 60 inputs; the shared per-joint module fits this local Δ best
@pytest.mark.parametrize(("kind", "min_r2", "max_error_ratio"), [("mlp", 0.85, 0.4), ("graph", 0.95, 0.15)])
def test_fit_recovers_the_known_residual_on_held_out_states(data, kind, min_r2, max_error_ratio):
    model = fitted(kind, data)
    test = data["test"]
    truth = known_residual(data["layout"], test.qvel)
    out = model.predict(data["layout"], test.qpos, test.qvel, test.ctrl, test.prev_ctrl)
    r2 = 1 - ((out["tau"] - truth) ** 2).mean() / truth.var()
    assert r2 > min_r2, r2
    _, nominal = one_step(data["setup"], test)
    _, augmented = one_step(data["setup"], test, ResidualHook(model))
    dof = data["layout"].dof
    e_nom = np.abs(nominal[:, dof] - test.next_qvel[:, dof]).mean()
    e_res = np.abs(augmented[:, dof] - test.next_qvel[:, dof]).mean()
    assert e_res < max_error_ratio * e_nom, (e_res, e_nom)


def test_gated_model_is_physics_far_from_its_data(littledog, data):
    model = fitted("mlp", data, steps=100)
    train = data["train"]
    far_qvel = train.qvel[:4].copy()
    far_qvel[:, data["layout"].dof] = 40.0  # rad/s: far beyond the excitation's ~1 rad/s
    out = model.predict(data["layout"], train.qpos[:4], far_qvel, train.ctrl[:4], train.prev_ctrl[:4])
    assert np.all(out["gate"] == 0) and np.all(out["tau"] == 0) and np.any(out["mean"] != 0)
    near = model.predict(data["layout"], train.qpos, train.qvel, train.ctrl, train.prev_ctrl)["gate"]
    assert near.mean() > 0.95  # in support the gate stays open
    sims = [Sim(littledog, 4, nthread=1, step_hooks=h) for h in ((), (ResidualHook(model),))]
    for sim in sims:
        sim.qpos[:], sim.qvel[:] = train.qpos[:4], far_qvel
        sim.step(train.ctrl[:4])
    assert np.array_equal(sims[0].qpos, sims[1].qpos) and np.array_equal(sims[0].qvel, sims[1].qvel)


def test_body_graph_model_runs_on_robots_with_other_joint_counts(data, biped, tmp_path):
    from robots.import_fixes import example_robot_data_dir

    path = fitted("graph", data, steps=100).save(tmp_path / "graph.pt")
    robots = [biped]
    erd = example_robot_data_dir()
    solo = erd / "robots" / "solo_description" / "robots" / "solo.urdf" if erd else None
    if solo is not None and solo.is_file():
        from robots.graph import load_robot
        from robots.importer import import_robot

        robots.append(load_robot(import_robot(solo, "solo8", dest_root=tmp_path) / "robot.yaml"))
    for robot in robots:
        hook = ResidualHook(ResidualModel.load(path))
        sim = Sim(robot, 2, nthread=1, step_hooks=[hook])
        for _ in range(5):
            sim.step(sim.ctrl.copy())
        assert hook.last["tau"].shape == (2, robot.compile().nu) != (2, 12)
        assert np.isfinite(sim.qpos).all() and np.isfinite(hook.last["tau"]).all()
    mlp = ResidualModel.build("mlp", data["layout"].names, members=2)
    with pytest.raises(UserError, match="fitted on joints FL_hip_abd.*fit kind=graph"):
        Sim(biped, 1, nthread=1, step_hooks=[ResidualHook(mlp)]).step()


def test_model_files_round_trip_with_weights_only(data, tmp_path):
    model = fitted("mlp", data, steps=20)
    loaded = ResidualModel.load(model.save(tmp_path / "m.pt"))
    tr, lay = data["test"], data["layout"]
    a = model.predict(lay, tr.qpos, tr.qvel, tr.ctrl, tr.prev_ctrl)
    b = loaded.predict(lay, tr.qpos, tr.qvel, tr.ctrl, tr.prev_ctrl)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert loaded.config["robot"] == "littledog" and loaded.gate.distance_threshold == model.gate.distance_threshold
    torch.save({"something": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(UserError, match="not a residual model"):
        ResidualModel.load(tmp_path / "other.pt")
    with pytest.raises(UserError, match="no such file"):
        ResidualModel.load(tmp_path / "missing.pt")
    with pytest.raises(UserError, match="unknown \\['qdd'\\].*did you mean 'qd'"):
        ResidualModel.build("mlp", lay.names, features=["qdd"])


def test_a_fit_with_no_signal_is_flagged_and_switched_off(data):
    """Labels with no structure (no sim gap, only noise): R² <= 0 on held-out episodes, zero output."""
    rng = np.random.default_rng(0)
    model = ResidualModel.build("mlp", data["layout"].names, hidden=(32, 32), members=3, robot="littledog")
    noise = 1e-9 * rng.standard_normal(data["tau"].shape)
    report = fit_residual(model, data["layout"], data["train"], noise, data["val"],
                          1e-9 * rng.standard_normal(data["val_tau"].shape), TrainConfig(steps=200, batch=128, eval_every=100))
    assert report["no_signal"] and report["val_r2"] <= 0
    train = data["train"]
    out = model.predict(data["layout"], train.qpos, train.qvel, train.ctrl, train.prev_ctrl)
    assert np.all(out["tau"] == 0)
    real = fitted("mlp", data, steps=100)
    assert real.predict(data["layout"], train.qpos, train.qvel, train.ctrl, train.prev_ctrl)["tau"].any()


def test_a_delayed_robot_replays_from_its_logged_state_with_its_delay_history(littledog):
    """The one replay (transfer.replay) rebuilds the delay history: a no-gap log replays exactly."""
    from transfer.parameter_set import ParameterSet
    from transfer.replay import covered, set_logged_state

    delay = {"actuator/.*/delay": 0.012}
    sim = Sim(littledog, 2, nthread=1, seed=3)
    sim.apply(ParameterSet.from_dict(delay))
    exc = ExcitationController(littledog, sim.model, amplitude_rad=0.08, seed=3)
    rows: dict[str, list] = {k: [] for k in ("time", "qpos", "qvel", "ctrl")}
    for _ in range(60):
        ctrl = exc(sim.time, sim.qpos, sim.qvel)
        for k, v in (("time", sim.time), ("qpos", sim.qpos), ("qvel", sim.qvel), ("ctrl", ctrl)):
            rows[k].append(np.array(v))
        sim.step(ctrl)
    meta = EpisodeMeta(robot="littledog", feet=tuple(littledog.meta.feet), control_dt_s=sim.dt)
    tr = Transitions.from_episodes([Episode(meta, {k: np.stack(v)[:, e] for k, v in rows.items()}) for e in range(2)])
    setup = ReplaySetup(littledog).with_values(delay)
    _, qvel = one_step(setup, tr)
    ok = covered(setup.sim(1), tr.hist_len)
    assert ok.sum() == len(tr) - 2 * 3  # 12 ms at 10 ms control steps: the first 3 rows of each log
    assert np.abs(qvel - tr.next_qvel)[ok].max() < 1e-9
    blind = setup.sim(len(tr))  # the reset history: what a replay without it would start from
    set_logged_state(blind, tr.qpos, tr.qvel, tr.time)
    blind.step(tr.ctrl)
    assert np.abs(blind.qvel - tr.next_qvel)[ok].max() > 1e-3
    layout = JointLayout.from_model(littledog, setup.sim(1).model)
    tau, _ = label_transitions(setup, layout, tr, refine=1, newton=2)
    assert np.isnan(tau[~ok]).all() and np.abs(tau[ok]).max() < 1e-6  # no gap: labels are zero
