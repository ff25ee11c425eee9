"""Sim: per-environment Params, bit-identical to a plain MjData loop, resets that never
compound, per-environment terrain boards, and divergence flags."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.params import resolve
from transfer.parameter_set import ParameterSet
from transfer.sim import Sim
from transfer.terrain import TerrainSpec

NSTEP = 25  # control steps per rollout


def _ctrl_sequence(sim: Sim, seed: int = 0) -> np.ndarray:
    """(NSTEP, nu) set-points: the nominal pose plus noise, so every joint moves."""
    rng = np.random.default_rng(seed)
    model = sim.model
    q0 = sim.graph.nominal_qpos(model)
    pose = np.array([q0[model.jnt_qposadr[model.actuator_trnid[a, 0]]] for a in range(model.nu)])
    return pose + 0.3 * rng.standard_normal((NSTEP, model.nu))


def _plain_rollout(sim: Sim, pset: ParameterSet | None, ctrls: np.ndarray) -> np.ndarray:
    """qpos after ctrls, on one MjData of a model copy that holds pset's values."""
    model = sim.model.__copy__()
    if pset:
        for param, values in pset.resolved(sim.model):
            param.write_model(model, values)
        mujoco.mj_setConst(model, mujoco.MjData(model))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    for u in ctrls:
        data.ctrl[:] = u
        for _ in range(sim.decimation):
            mujoco.mj_step(model, data)
    return data.qpos.copy()


def test_apply_writes_values_to_the_given_envs_only(biped):
    sim = Sim(biped, 4, nthread=1)
    pelvis = sim.model.body("pelvis").id
    knees = [sim.model.actuator(n).id for n in ("L_knee", "R_knee")]
    sim.apply(ParameterSet.from_dict({"body/pelvis/mass": "*1.5", "actuator/.*_knee/kp": 25.0}), ids=[1, 3])
    assert sim.read("body/pelvis/mass").ravel().tolist() == [2.0, 3.0, 2.0, 3.0]
    assert sim.read("body/pelvis/mass", [3]).ravel().tolist() == [3.0]
    assert sim.batch.expanded("body_mass")[:, pelvis].tolist() == [2.0, 3.0, 2.0, 3.0]
    gain, bias = sim.batch.expanded("actuator_gainprm"), sim.batch.expanded("actuator_biasprm")
    assert gain[:, knees, 0].tolist() == [[20.0] * 2, [25.0] * 2, [20.0] * 2, [25.0] * 2]
    assert bias[:, knees, 1].tolist() == [[-20.0] * 2, [-25.0] * 2, [-20.0] * 2, [-25.0] * 2]
    # a second, different set replaces values; it does not stack on the first
    sim.apply(ParameterSet.from_dict({"body/pelvis/mass": 2.5}), ids=[3])
    assert sim.read("body/pelvis/mass").ravel().tolist() == [2.0, 3.0, 2.0, 2.5]


def test_relative_set_applied_twice_does_not_compound(biped):
    sim = Sim(biped, 2, nthread=1)
    ps = ParameterSet.from_dict({"body/pelvis/mass": "*1.5", "joint/.*_knee/damping": "+0.03"})
    for _ in range(2):
        sim.apply(ps, ids=[1])
        sim.reset()
    assert sim.read("body/pelvis/mass").ravel().tolist() == [2.0, 3.0]
    np.testing.assert_allclose(sim.read("joint/.*_knee/damping")[:, :, 0], [[0.02, 0.02], [0.05, 0.05]], rtol=1e-12)


@pytest.mark.parametrize("robot", ["biped", "littledog"])
def test_identical_envs_are_bit_identical_to_a_plain_loop(robot, request):
    graph = request.getfixturevalue(robot)
    base = graph.meta.base_body
    heavy = ParameterSet.from_dict({f"body/{base}/mass": "*1.3", "actuator/.*/kp": "*0.7"})
    damped = ParameterSet.from_dict({"joint/.*/damping": "+0.05", "option/gravity": [0.0, 0.0, -8.0]})
    sim = Sim(graph, 5, nthread=2)
    sim.apply(heavy, ids=[0, 1])
    sim.apply(damped, ids=[2, 3])
    sim.reset()
    ctrls = _ctrl_sequence(sim)
    for u in ctrls:
        sim.step(np.broadcast_to(u, (sim.num_envs, sim.model.nu)))
    q = sim.qpos.copy()
    assert not sim.diverged.any()
    assert np.array_equal(q[0], q[1]) and np.array_equal(q[2], q[3])
    assert not np.array_equal(q[0], q[2]) and not np.array_equal(q[0], q[4])
    assert np.array_equal(q[0], _plain_rollout(sim, heavy, ctrls))
    assert np.array_equal(q[2], _plain_rollout(sim, damped, ctrls))
    assert np.array_equal(q[4], _plain_rollout(sim, None, ctrls))


def test_reset_hook_scaling_mass_from_nominal_never_compounds(biped):
    samples = []

    def scale_mass(sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        s = rng.uniform(0.8, 1.2, len(ids))
        samples.append(s)
        sim.write("body/pelvis/mass", sim.nominal("body/pelvis/mass")[None] * s[:, None, None], ids)

    sim = Sim(biped, 3, nthread=1, reset_hooks=[scale_mass])
    for _ in range(5):
        sim.reset()
    mass = sim.read("body/pelvis/mass").ravel()
    assert len(samples) == 6  # the constructor resets once
    assert np.all((mass >= 0.8 * 2.0) & (mass <= 1.2 * 2.0))
    np.testing.assert_array_equal(mass, 2.0 * samples[-1])
    # the hook's set_const: the subtree masses follow the sampled masses
    legs = 0.3 + 0.2 + 0.3 + 0.2  # thighs and shins [kg]
    subtree = sim.batch.expanded("body_subtreemass")[:, sim.model.body("pelvis").id]
    np.testing.assert_allclose(subtree, mass + legs, rtol=1e-12)
    sim.reset([1])  # only env 1 draws again
    assert sim.read("body/pelvis/mass")[[0, 2]].ravel().tolist() == mass[[0, 2]].tolist()
    assert sim.read("body/pelvis/mass")[1].item() == 2.0 * samples[-1][0]


def test_set_const_updates_derived_quantities_per_env(biped):
    sim = Sim(biped, 3, nthread=1)
    pelvis = sim.model.body("pelvis").id
    total = sim.model.body_subtreemass[pelvis]
    sim.write("body/pelvis/mass", 5.0, ids=[1])
    before = sim.batch.expanded("body_subtreemass")
    assert before is None or before[1, pelvis] == total  # nothing derived yet
    sim.set_const(np.array([1]))
    subtree = sim.batch.expanded("body_subtreemass")[:, pelvis]
    np.testing.assert_allclose(subtree, [total, total + 3.0, total], rtol=1e-12)
    # the plain model handed out for env 1 (rendering, checks) carries the derived value too
    m1, _ = sim.data(1)
    assert m1.body_subtreemass[pelvis] == pytest.approx(total + 3.0)


def test_per_env_terrain_boards(littledog):
    steps = TerrainSpec("steps", 8.0, 0, resolution_m=0.05)
    slope = TerrainSpec("slope", 10.0, 1, resolution_m=0.05)
    sim = Sim(littledog, 3, terrain=[steps, steps, slope], nthread=1)
    x = np.linspace(-0.9, 1.8, 12)
    y = np.full_like(x, 0.1)
    ground = sim.ground_height(np.repeat(x[:, None], 3, 1), np.repeat(y[:, None], 3, 1)).T  # (env, point)
    np.testing.assert_array_equal(ground[0], ground[1])
    assert np.abs(ground[0] - ground[2]).max() > 0.02
    # each environment's MuJoCo model carries its own board: ray casts agree with it
    pnt = np.stack([x, y, np.ones_like(x)], axis=-1)
    dist, geom = sim.batch.ray(pnt, np.array([0.0, 0.0, -1.0]))
    assert (geom == sim.model.geom("terrain").id).all()
    np.testing.assert_allclose(1.0 - dist, ground, atol=1e-6)
    # Params per environment on boards, and the boards run
    sim.apply(ParameterSet.from_dict({"body/trunk/mass": 2.4}), ids=[2])
    assert sim.read("body/trunk/mass").ravel().tolist() == [2.0, 2.0, 2.4]
    assert sim.data(2)[0].body_subtreemass[sim.model.body("trunk").id] == pytest.approx(3.4)
    sim.reset()
    for u in _ctrl_sequence(sim)[:10]:
        sim.step(np.broadcast_to(u, (3, sim.model.nu)))
    assert np.isfinite(sim.qpos).all() and not sim.diverged.any()
    assert np.array_equal(sim.qpos[0], sim.qpos[1]) and not np.array_equal(sim.qpos[0], sim.qpos[2])


def test_divergence_flags_only_that_env(biped):
    sim = Sim(biped, 3, nthread=1)
    sim.qvel[1] = 1e12
    sim.step()
    assert sim.diverged.tolist() == [False, True, False]
    sim.step()
    assert not sim.diverged.any()
    sim.qpos[2, 0] = np.nan
    sim.step()
    assert sim.diverged.tolist() == [False, False, True]


# fails today: MuJoCo's auto-reset zeroes the warning counters before counting the new
# one, so a second divergence leaves the count at 1 and `counts > self._warn` misses it
def test_divergence_is_flagged_again_in_the_same_env(biped):
    sim = Sim(biped, 2, nthread=1)
    sim.qvel[1] = 1e12
    sim.step()
    assert sim.diverged.tolist() == [False, True]
    sim.qvel[1] = 1e12
    sim.step()
    assert sim.diverged.tolist() == [False, True]


# fails today: reset zeroes the counters but Sim._warn keeps the old count
def test_divergence_is_flagged_after_a_reset(biped):
    sim = Sim(biped, 2, nthread=1)
    sim.qvel[0] = 1e12
    sim.step()
    sim.reset()
    sim.qvel[0] = 1e12
    sim.step()
    assert sim.diverged.tolist() == [True, False]


def test_param_is_resolved_once_and_cached(biped):
    sim = Sim(biped, 1, nthread=1)
    assert sim.param("body/pelvis/mass") is sim.param("body/pelvis/mass")
    assert sim.param("body/pelvis/mass").names == resolve("body/pelvis/mass", sim.model).names
