"""The batched window residual (sysid.methods.batch, Replay.residual_fn) against mujoco.sysid's own.

Every number the fits see must be the one mujoco.sysid's build_residual_fn computes
(`Replay.mjs_residual_fn`), bit for bit and in the same memory order (BLAS rounds a
product of C- and F-ordered operands differently, and the fits multiply residuals and
Jacobians): on the arm (a delay, no contacts) and on
LittleDog standing (contacts, the free joint's quaternion), at the logged states and
after the states moved and got their projections (`shooting.recentre`), with the
smooth-delay surrogate, for one point and for columns. The batched `recentre` is
checked against the one-window-at-a-time reference below.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from test_sysid_support import ARM_TRUTH, record_arm, record_littledog, sensor_noise, write_arm

from robots.graph import load_robot
from sysid import data
from sysid.methods import batch, shooting
from sysid.methods.replay import Replay
from sysid.problem import build_problem

NOISE = sensor_noise(qpos=1e-3, qvel=2e-2)
DOG_TRUTH = {"body/trunk/mass": 2.4, "actuator/.*/kp": 10.8, "joint/.*/damping": 0.02, "geom/.*_foot/friction": 1.1}


@pytest.fixture(scope="module")
def arm_problem(tmp_path_factory):
    arm = load_robot(write_arm(tmp_path_factory.mktemp("robots")))
    ep = record_arm(arm, ARM_TRUTH, 2.0, NOISE)
    return build_problem(arm, [ep], list(ARM_TRUTH), window_s=0.3, max_windows=4)


@pytest.fixture(scope="module")
def dog_problem():
    ep = record_littledog(DOG_TRUTH, 1.2, NOISE, amplitude_rad=0.1)
    return build_problem(load_robot("littledog"), [ep], list(DOG_TRUTH), window_s=0.2, max_windows=3)


def _columns(replay: Replay, numbers: dict, free: list[str]):
    pdict = replay.parameters(numbers, free)
    x = pdict.as_vector()
    return pdict, np.stack([x, 1.03 * x, 0.97 * x], axis=1)


def _same_as_mujoco_sysid(replay: Replay, numbers: dict, free: list[str]) -> None:
    pdict, cols = _columns(replay, numbers, free)
    for x in (cols[:, 0], cols):
        ours, _, _ = replay.residual_fn(x, pdict)
        left = pdict.as_vector()
        theirs, _, _ = replay.mjs_residual_fn(x, pdict)
        assert np.array_equal(left, pdict.as_vector()) and np.array_equal(left, cols[:, -1] if x.ndim > 1 else x)
        assert len(ours) == len(theirs) == len(replay.windows)
        for a, b in zip(ours, theirs):
            assert a.shape == b.shape and a.strides == b.strides  # memory order too (module docstring)
            np.testing.assert_array_equal(a, b)
    jac = replay.jacobian(pdict, cols[:, 0])
    replay.residual_fn = replay.mjs_residual_fn  # the instance's residual through mujoco.sysid
    try:
        want = replay.jacobian(pdict, cols[:, 0])
    finally:
        del replay.residual_fn
    assert jac.strides == want.strides
    np.testing.assert_array_equal(jac, want)
    np.testing.assert_array_equal(jac.T @ jac, want.T @ want)


@pytest.mark.parametrize("which", ["arm_problem", "dog_problem"])
def test_batched_residual_is_mujoco_sysids_to_the_bit(which, request):
    problem = request.getfixturevalue(which)
    truth = ARM_TRUTH if which == "arm_problem" else DOG_TRUTH
    replay = Replay(problem, nthread=2)
    numbers = {fp.address: fp.start for fp in problem.params}
    free = [a for a in truth if not a.endswith("/delay")]
    _same_as_mujoco_sysid(replay, numbers, free)  # logged states, no projection
    pdict = replay.parameters(numbers, [])  # nothing free: x is empty, one column
    np.testing.assert_array_equal(replay.residual(pdict), np.concatenate(replay.mjs_residual_fn(pdict.as_vector(), pdict)[0]))
    shooting.recentre(replay, numbers, move=True)  # states moved, projected, weighted
    assert all(b is not None for b in replay.basis) and any(np.any(p != 0) for p in replay.prior)
    replay.weight[0] = 0.5
    replay.rebuild()
    hits = replay.cache_hits
    _same_as_mujoco_sysid(replay, numbers, free)  # the same states: the errors come from the cache
    assert replay.cache_hits > hits
    replay.smooth_delay = True
    _same_as_mujoco_sysid(replay, numbers, free)


def test_one_rollout_call_for_every_window_and_column(arm_problem, monkeypatch):
    """A residual at k columns is one mujoco.rollout call for all windows (chunks only past CHUNK_BYTES)."""
    calls = []
    real = rollout.rollout

    def counting(models, *args, **kwargs):
        calls.append(len(models))
        return real(models, *args, **kwargs)

    monkeypatch.setattr(batch.rollout, "rollout", counting)
    replay = Replay(arm_problem, nthread=2)
    numbers = {fp.address: fp.start for fp in arm_problem.params}
    pdict, cols = _columns(replay, numbers, ["actuator/.*/kp", "body/fore/mass"])
    replay.residual(pdict, cols)
    assert calls == [3 * len(replay.windows)]
    monkeypatch.setattr(batch, "CHUNK_BYTES", 1)  # one trajectory per thread and call
    small = Replay(arm_problem, nthread=2)
    calls.clear()
    np.testing.assert_array_equal(small.residual(pdict, cols), replay.residual(pdict, cols))
    assert calls == [2] * (3 * len(replay.windows) // 2) + [1] * (3 * len(replay.windows) % 2)


def test_cached_columns_are_reused_until_the_states_change(arm_problem):
    replay = Replay(arm_problem, nthread=1)
    numbers = {fp.address: fp.start for fp in arm_problem.params}
    pdict, cols = _columns(replay, numbers, ["actuator/.*/kp"])
    first = replay.residual(pdict, cols)
    assert replay.cache_hits == 0
    again = replay.residual(pdict, cols[:, ::-1])
    assert replay.cache_hits == 3
    np.testing.assert_array_equal(again, first[:, ::-1])
    replay.states[0] = shooting.perturb(arm_problem.model, replay.states[0], np.full(2 * arm_problem.model.nv, 1e-3))
    np.testing.assert_array_equal(replay.residual(pdict, cols), first)  # states count from rebuild() on
    replay.rebuild()
    moved = replay.residual(pdict, cols)
    assert replay.cache_hits == 6
    w = replay.windows[0].rows * 2 * arm_problem.model.nv
    assert np.all(moved[:w] != first[:w]) and np.array_equal(moved[w:], first[w:])


def test_the_cache_is_keyed_by_the_numbers_the_model_is_built_from(arm_problem):
    """A scaled value one ulp off that writes the same number into the model is the same column."""
    replay = Replay(arm_problem, nthread=1)
    numbers = {fp.address: fp.start for fp in arm_problem.params}
    fp = arm_problem.param("actuator/.*/kp")  # scale 20: neighbouring values can write the same kp
    pdict = replay.parameters(numbers, [fp.address])
    # a value whose upper neighbour writes the same kp (x * scale rounds alike)
    x = next(np.array([v]) for v in 1.7 + 1e-3 * np.arange(100) if np.nextafter(v, 2.0) * fp.scale == v * fp.scale)
    same = [np.nextafter(x, 2.0)]
    other = [v for v in (x * (1 + 1e-12),) if v[0] * fp.scale != x[0] * fp.scale]
    assert same[0] != x and other, (x, fp.scale)
    first = replay.residual(pdict, x)
    np.testing.assert_array_equal(replay.residual(pdict, same[0]), first)
    assert replay.cache_hits == 1
    np.testing.assert_array_equal(np.concatenate(replay.mjs_residual_fn(same[0], pdict)[0]), first)
    replay.residual(pdict, other[0])
    assert replay.cache_hits == 1


def _recentre_one_window_at_a_time(replay: Replay, numbers: dict, step=shooting.STEP, inner=shooting.INNER):
    """`shooting.recentre` as a loop over windows, one rollout call per window and step (the reference)."""
    problem = replay.problem
    model = replay.build_model(replay.parameters(numbers, []))
    n = 2 * model.nv
    datas = [mujoco.MjData(model) for _ in range(replay.nthread)]
    eye = np.eye(n)
    before, marginal = [], []
    for i, w in enumerate(replay.windows):
        ep = problem.episodes[w.episode]
        base = replay.states[i]
        ctrl = data.physics_ctrl(ep, w, problem.substeps)[:-1][None]
        _, qpos, qvel = data.measured(ep, w)
        meas = np.hstack([qpos, qvel])

        def errors(starts, ctrl=ctrl, meas=meas, w=w):
            states, _ = rollout.rollout(model, datas, np.asarray(starts), ctrl, persistent_pool=True)
            return np.array([replay.weighted_error(replay.predicted_rows(s, w.rows), meas) for s in states])

        rows = errors([base] + [shooting.perturb(model, base, step * eye[k] * replay.sigma) for k in range(n)])
        r0 = rows[0]
        sens = (rows[1:] - r0).T / step
        r_now = r0
        for _ in range(inner):
            now, prior = replay.states[i], replay.prior[i]
            steps = shooting._damped_steps(sens, r_now, prior)
            trials = [shooting.perturb(model, now, dd * replay.sigma) for dd in steps]
            r_try = errors(trials)
            costs = [r @ r + (prior + dd) @ (prior + dd) for dd, r in zip(steps, r_try)]
            k = int(np.argmin(costs))
            if costs[k] >= (1.0 - 1e-4) * (r_now @ r_now + prior @ prior):
                break
            replay.states[i], replay.prior[i], r_now = trials[k], prior + steps[k], r_try[k]
        basis = np.linalg.qr(np.vstack([sens, eye]))[0]
        replay.basis[i] = basis
        b = np.concatenate([r_now, replay.prior[i]])
        marginal.append(float(np.sqrt(np.mean((b - basis @ (basis.T @ b)) ** 2))))
        before.append(np.mean(r0**2))
    marginal_ = np.asarray(marginal)
    c = shooting.ROBUST * float(np.median(marginal_))
    replay.weight = list(np.where(marginal_ > c, (c / marginal_) ** 2, 1.0))
    replay.rebuild()
    prior_all = np.concatenate(replay.prior)
    return {"rms_before": float(np.sqrt(np.mean(before))), "prior_rms": float(np.sqrt(np.mean(prior_all**2))),
            "downweighted": int(np.sum(marginal_ > c))}


def test_batched_recentre_is_the_window_by_window_one(dog_problem):
    """All windows' sensitivities and chord steps in batches: the same states, priors, bases and weights."""
    problem = dataclasses.replace(dog_problem, params=dog_problem.params)
    numbers = {fp.address: fp.start for fp in problem.params}
    ours, ref = Replay(problem, nthread=2), Replay(problem, nthread=2)
    for _ in range(2):  # the second from moved states, with priors
        got, want = shooting.recentre(ours, numbers), _recentre_one_window_at_a_time(ref, numbers)
        assert got == want and want["prior_rms"] > 0
        for name in ("states", "prior", "basis"):
            for a, b in zip(getattr(ours, name), getattr(ref, name)):
                np.testing.assert_array_equal(a, b)
        assert ours.weight == ref.weight
