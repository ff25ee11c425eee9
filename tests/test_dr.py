"""Domain randomization terms: bounds, seeds, no compounding, physics of pushes and
tilts, observation noise, curriculum, one-line config errors, and `s2r dr show`."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from omegaconf import OmegaConf

from robots.errors import UserError
from robots.graph import load_robot
from transfer.dr import (
    Curriculum,
    CurriculumState,
    GravityTilt,
    InertiaTerm,
    ObservationNoise,
    ParamTerm,
    Push,
    TerrainTerm,
    build_dr,
    widen,
)
from transfer.dr.distributions import DISTRIBUTIONS, TRUNC_SIGMAS
from transfer.dr.param_terms import MODES
from transfer.sim import Sim

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "dr"


@pytest.fixture(scope="module")
def dog():
    return load_robot("littledog")


@pytest.fixture(scope="module")
def dog_model(dog):
    return Sim(dog, 1, nthread=1).model


def _sim(graph, hooks, n=16, seed=0, step_hooks=()):
    return Sim(graph, n, nthread=1, seed=seed, reset_hooks=hooks, step_hooks=step_hooks)


def _term(entry: dict):
    return next(iter(build_dr({"t": entry}).terms.values()))


# ---------------------------------------------------------------- distributions, modes


@pytest.mark.parametrize("distribution", DISTRIBUTIONS)
@pytest.mark.parametrize("mode", MODES)
def test_samples_stay_in_bounds_and_match_the_cdf(distribution, mode):
    nominal = np.array([[2.0, -1.0, 0.5], [0.1, 3.0, -2.0]])  # (n=2, width=3), signs mixed
    term = ParamTerm("body/.*/com", 0.5, 1.5, mode=mode, distribution=distribution)
    values = term.sample(nominal, np.random.default_rng(0), 4000)
    lo, hi = term.support(nominal)
    assert values.shape == (4000, 2, 3)
    assert np.all(values >= lo - 1e-12) and np.all(values <= hi + 1e-12)
    # the spread reaches both ends, and the empirical CDF is term.cdf
    assert np.all(values.min(0) < lo + 0.1 * (hi - lo)) and np.all(values.max(0) > hi - 0.1 * (hi - lo))
    for q in (0.1, 0.5, 0.9):
        x = np.quantile(values, q, axis=0)
        np.testing.assert_allclose(term.cdf(nominal, x), q, atol=0.03)


def test_truncnormal_is_centred_with_quarter_width_sigma():
    term = ParamTerm("body/trunk/mass", 0.8, 1.2, distribution="truncnormal")
    x = term.sample(np.ones((1, 1)), np.random.default_rng(1), 20000)[:, 0, 0]
    sigma = 0.4 / (2 * TRUNC_SIGMAS)
    assert x.mean() == pytest.approx(1.0, abs=0.003)
    assert 0.85 * sigma < x.std() < 0.92 * sigma  # a normal truncated at ±2σ keeps 88 % of σ
    assert term.cdf(np.ones((1, 1)), np.array([[[0.8]], [[1.0]], [[1.2]]])).ravel() == pytest.approx([0, 0.5, 1])


def test_per_component_bounds_and_point_masses():
    term = ParamTerm("geom/terrain/solref", [0.5, 1.0], [2.0, 1.0])  # timeconst scaled, dampratio kept
    v = term.sample(np.array([[0.02, 1.0]]), np.random.default_rng(0), 500)
    assert np.all(v[:, 0, 1] == 1.0) and 0.01 <= v[:, 0, 0].min() < v[:, 0, 0].max() <= 0.04


def test_tv_distance_small_for_same_distribution_and_one_for_disjoint():
    term = ParamTerm("actuator/.*/kp", 0.8, 1.2)
    nominal = np.full((2, 1), 12.0)
    same = term.sample(nominal, np.random.default_rng(5), 5000)
    assert np.all(term.tv_distance(nominal, same) < 0.05)
    assert np.all(term.tv_distance(nominal, np.full((3, 2, 1), 20.0)) > 0.95)


# ---------------------------------------------------------------- in a Sim


def test_same_seed_same_values_other_seed_other_values(dog):
    term = ParamTerm("actuator/.*/kp", 0.8, 1.2)
    a, b, c = (_sim(dog, [term], seed=s).read("actuator/.*/kp") for s in (0, 0, 1))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_resets_never_compound(dog):
    term = ParamTerm("body/.*/mass", 0.9, 1.1)
    fixed = ParamTerm("joint/.*/damping", 1.5, 1.5)
    sim = _sim(dog, [term, fixed], n=8)
    mass0, damping0 = sim.nominal("body/.*/mass"), sim.nominal("joint/.*/damping")
    for _ in range(10):
        sim.reset()
        factor = sim.read("body/.*/mass") / mass0
        assert np.all(factor >= 0.9 - 1e-12) and np.all(factor <= 1.1 + 1e-12)
        np.testing.assert_allclose(sim.read("joint/.*/damping"), np.broadcast_to(damping0 * 1.5, (8, 12, 1)))
    sim.reset(np.array([0, 3]))  # a partial reset leaves the others alone
    assert np.all(sim.read("body/.*/mass") / mass0 <= 1.1 + 1e-12)


def test_shared_draw_gives_every_element_one_factor(dog):
    term = ParamTerm("geom/.*_foot/friction", 0.5, 1.5, per_element=False)
    sim = _sim(dog, [term])
    f = sim.read("geom/.*_foot/friction")[..., 0] / sim.nominal("geom/.*_foot/friction")[:, 0]
    np.testing.assert_allclose(f, f[:, :1].repeat(4, axis=1))  # one factor per env
    assert f[:, 0].std() > 0.05  # but differing across envs
    own = _sim(dog, [ParamTerm("geom/.*_foot/friction", 0.5, 1.5)]).read("geom/.*_foot/friction")
    assert own[..., 0].std(axis=1).min() > 0


def test_direct_spring_ground_of_the_hopper_is_randomized():
    stiffness = ParamTerm("terrain/stiffness", 0.5, 2.0)
    sim = _sim(load_robot("hopper"), [stiffness, ParamTerm("terrain/damping", 0.5, 2.0)])
    k, b = sim.read("terrain/stiffness")[:, 0, 0], sim.read("terrain/damping")[:, 0, 0]
    assert np.all((100.0 <= k) & (k <= 400.0)) and np.all((2.5 <= b) & (b <= 10.0)) and np.ptp(k) > 50
    with pytest.raises(dataclasses.FrozenInstanceError):
        stiffness.low = 0.1  # type: ignore[misc]


def test_inertia_term_keeps_bodies_valid(dog):
    sim = _sim(dog, [InertiaTerm(".*", 0.5, 1.5)], n=32)
    mass, inertia = sim.read("body/.*/mass")[..., 0], sim.read("body/.*/inertia")
    assert np.all(mass > 0) and np.all(inertia > 0)
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        assert np.all(inertia[..., i] + inertia[..., j] >= inertia[..., k] * (1 - 1e-12))
    # one factor per body: inertia moves with mass
    ratio = inertia / mass[..., None]
    np.testing.assert_allclose(ratio, np.broadcast_to(ratio[:1], ratio.shape), rtol=1e-10)
    assert np.ptp(mass[:, 0]) > 0


def _float_free(sim, ids, rng):
    """No gravity, no armature (rotor inertia is not Newtonian), lifted clear of the
    ground: only the push changes the momentum."""
    sim.write("option/gravity", np.zeros(3), ids)
    sim.write("joint/.*/armature", 0.0, ids)
    sim.qpos[ids, 2] += 1.0


def _momentum(sim, env):
    model, data = sim.data(env)
    mujoco.mj_subtreeVel(model, data)
    return data.subtree_linvel[1] * model.body_subtreemass[1]


def test_push_gives_its_impulse_at_drawn_times_only(dog):
    push = Push(interval_s=(0.05, 0.08), impulse_n_s=0.3, body="trunk")
    sim = _sim(dog, [_float_free, push], n=4, step_hooks=[push.step])
    xfrc = sim.batch.bind("xfrc_applied")
    trunk = sim.model.body("trunk").id
    push_times, kicks = [], []
    for _ in range(int(0.5 / sim.dt)):
        before = np.stack([_momentum(sim, e) for e in range(4)])
        t = sim.time.copy()
        sim.step()
        after = np.stack([_momentum(sim, e) for e in range(4)])
        on = np.abs(xfrc[:, trunk, :2]).sum(1) > 0
        push_times += [(e, t[e]) for e in np.flatnonzero(on)]
        kicks += [after[e] - before[e] for e in np.flatnonzero(on)]
        quiet = ~on
        # no push, no change (but for the integrator's O(dt²) momentum error once moving)
        np.testing.assert_allclose(after[quiet], before[quiet], atol=1e-4)
    assert len(kicks) >= 4 * 5
    kicks = np.array(kicks)
    np.testing.assert_allclose(np.linalg.norm(kicks[:, :2], axis=1), 0.3, rtol=1e-3)
    np.testing.assert_allclose(kicks[:, 2], 0.0, atol=1e-4)
    for env in range(4):
        t = np.array([tt for e, tt in push_times if e == env])
        gaps = np.diff(t)
        assert np.all(gaps >= 0.05 - 1e-9) and np.all(gaps <= 0.08 + sim.dt + 1e-9)


def test_gravity_tilt_keeps_magnitude(dog):
    sim = _sim(dog, [GravityTilt(10.0)], n=64)
    g = sim.read("option/gravity")[:, 0]
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 9.81)
    tilt = np.degrees(np.arccos(-g[:, 2] / 9.81))
    assert tilt.max() <= 10.0 + 1e-9 and tilt.max() > 5.0 and np.ptp(np.arctan2(g[:, 1], g[:, 0])) > 3


def test_observation_noise_statistics():
    noise = ObservationNoise(std=0.1, bias_std=0.5)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="reset"):
        noise.apply(np.zeros((3, 2)), rng)
    noise.reset(np.arange(4000), rng, n_obs=3)
    obs = np.ones((4000, 3))
    a, b = noise.apply(obs, rng), noise.apply(obs, rng)
    assert noise.bias.std() == pytest.approx(0.5, rel=0.05)
    assert (a - b).std() == pytest.approx(0.1 * np.sqrt(2), rel=0.05)  # white noise only
    np.testing.assert_allclose((a + b) / 2 - 1.0, noise.bias, atol=0.5)
    assert np.corrcoef((a - 1.0).ravel(), noise.bias.ravel())[0, 1] > 0.95
    old = noise.bias.copy()
    noise.reset(np.array([0]), rng, n_obs=3)  # only env 0 redraws
    assert not np.allclose(noise.bias[0], old[0]) and np.array_equal(noise.bias[1:], old[1:])


def test_every_shipped_config_runs_on_littledog(dog, dog_model):
    # from_sysid and perceptive_sysid need an identified.yaml (sysid_result=...): tests/test_sysid_* cover it
    from hydra import compose, initialize_config_dir

    for path in sorted(p for p in CONFIGS.glob("*.yaml") if "sysid_result" not in p.read_text()):
        with initialize_config_dir(config_dir=str(CONFIGS.parent), version_base=None):  # a config's defaults too
            dr = build_dr(compose("train", overrides=[f"dr={path.stem}"]).dr, dog_model)
        sim = _sim(dog, dr.reset_hooks(), n=4, step_hooks=dr.step_hooks())
        for _ in range(20):
            sim.step(np.zeros((4, sim.model.nu)))
        assert np.all(np.isfinite(sim.qpos)) and not sim.diverged.any(), path.name


# ---------------------------------------------------------------- terrain, curriculum


def test_terrain_term_draws_boards_in_range():
    term = TerrainTerm(classes=["rough", "steps", "flat"], heights_cm=(2.0, 6.0), seeds=(10, 12))
    boards = term.sample_boards(200, np.random.default_rng(0))
    assert boards == term.sample_boards(200, np.random.default_rng(0))
    assert {b.kind for b in boards} == {"rough", "steps", "flat"}
    assert all(2.0 <= b.height_cm <= 6.0 for b in boards if b.kind != "flat")
    assert {b.seed for b in boards} == {10, 11, 12} and len(set(boards)) < 60
    with pytest.raises(UserError, match="did you mean 'rough'"):
        TerrainTerm(classes=["rouhg"], heights_cm=(1, 2), seeds=(0, 1))


def test_curriculum_widens_monotonically_and_one_is_identity():
    term = ParamTerm("actuator/.*/kp", 0.6, 1.4)
    log_term = ParamTerm("joint/.*/damping", 0.25, 4.0, distribution="loguniform")
    assert widen(term, 1.0) is term
    widths = [widen(term, f).high - widen(term, f).low for f in (0.0, 0.2, 0.5, 1.0)]
    assert widths == sorted(widths) and widths[0] == 0 and widths[-1] == pytest.approx(0.8)
    assert widen(term, 0.5).low == pytest.approx(0.8) and widen(term, 0.5).high == pytest.approx(1.2)
    half = widen(log_term, 0.5)  # log space: geometric centre 1, bounds stay positive
    assert (half.low, half.high) == pytest.approx((0.5, 2.0))
    assert widen(TerrainTerm(["gap"], (2.0, 10.0), (0, 9)), 0.25).heights_cm == (2.0, 4.0)
    state = CurriculumState(Curriculum(start=0.2, end=1.0, steps=4))
    factors = [state.factor] + [state.update() for _ in range(6)]
    assert factors == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0])
    on_success = CurriculumState(Curriculum(0.0, 1.0, 2, mode="success", success_threshold=0.7))
    assert [on_success.update(success=s) for s in (0.5, 0.8, 0.6, 0.9)] == [0.0, 0.5, 0.5, 1.0]
    dr = build_dr({"kp": {"_target_": "transfer.dr.ParamTerm", "param": "actuator/.*/kp", "low": 0.6, "high": 1.4}})
    assert CurriculumState(Curriculum(0.5, 1.0, 10)).apply(dr).terms["kp"].low == pytest.approx(0.8)


def test_a_curriculum_limited_to_the_terrain_keeps_the_param_ranges():
    dr = build_dr({
        "kp": {"_target_": "transfer.dr.ParamTerm", "param": "actuator/.*/kp", "low": 0.6, "high": 1.4},
        "terrain": {"_target_": "transfer.dr.TerrainTerm", "classes": ["slope"], "heights_cm": [0.0, 12.0],
                    "seeds": [0, 9]},
        "cur": {"_target_": "transfer.dr.Curriculum", "start": 0.25, "steps": 3, "terms": ["terrain"]},
    })
    now = CurriculumState(dr.curriculum).apply(dr)
    assert now.terms["kp"] is dr.terms["kp"] and now.terrain().heights_cm == (0.0, 3.0)
    with pytest.raises(UserError, match="not entries"):
        CurriculumState(Curriculum(terms=["terain"])).apply(dr)


# ---------------------------------------------------------------- errors


def _one_line_error(cfg, model=None) -> str:
    with pytest.raises(UserError) as err:
        build_dr(cfg, model)
    message = str(err.value)
    assert "\n" not in message
    return message


def test_bad_entries_are_one_line_errors(dog_model):
    base = {"_target_": "transfer.dr.ParamTerm", "param": "body/trunk/mass", "low": 0.9, "high": 1.1}
    msg = _one_line_error({"trunk_mass": {**base, "param": "body/trnk/mass"}}, dog_model)
    assert msg.startswith("dr.trunk_mass:") and "'trunk'" in msg
    msg = _one_line_error({"trunk_mass": {**base, "low": 1.3, "high": 1.2}})
    assert "dr.trunk_mass" in msg and "low=1.3 > high=1.2" in msg
    msg = _one_line_error({"trunk_mass": {**base, "hgih": 1.2}})
    assert "'hgih'" in msg and "did you mean 'high'" in msg and "per_element" in msg
    assert "did you mean 'truncnormal'" in _one_line_error({"m": {**base, "distribution": "truncnormal_"}})
    assert "did you mean 'offset'" in _one_line_error({"m": {**base, "mode": "ofset"}})
    assert "loguniform needs bounds > 0" in _one_line_error({"m": {**base, "low": 0.0, "distribution": "loguniform"}})
    assert "missing 'high'" in _one_line_error({"m": {k: v for k, v in base.items() if k != "high"}})
    assert "did you mean 'transfer.dr.ParamTerm'" in _one_line_error({"m": {**base, "_target_": "transfer.dr.ParmTerm"}})
    assert "< 0" in _one_line_error({"m": {**base, "mode": "offset", "low": -3.0, "high": 0.0}}, dog_model)
    assert "width 3" in _one_line_error({"m": {**base, "param": "body/trunk/com", "low": [0, 0], "high": [1, 1]}}, dog_model)
    twice = {"a": base, "b": {**base, "param": "body/.*/mass"}}
    assert "both dr.a and dr.b" in _one_line_error(twice, dog_model)


def test_delay_beyond_the_history_buffer_is_an_error(dog_model):
    delay = {"_target_": "transfer.dr.ParamTerm", "param": "actuator/.*/delay", "low": 0.0, "high": 0.05,
             "mode": "absolute"}
    assert "40 ms" in _one_line_error({"delay": delay}, dog_model)
    build_dr({"delay": {**delay, "high": 0.02}}, dog_model)
    hopper = Sim(load_robot("hopper"), 1, nthread=1).model
    msg = _one_line_error({"delay": {**delay, "high": 0.01}}, hopper)
    assert "max_delay_s" in msg


# ---------------------------------------------------------------- s2r dr show


@pytest.mark.slow
def test_dr_show_lists_every_term(tmp_path):
    env = {**os.environ, "S2R_ROBOTS": str(tmp_path / "user_robots")}
    r = subprocess.run(
        [sys.executable, "-m", "transfer.cli", "dr", "show", "robot=littledog", "dr=wide", f"hydra.run.dir={tmp_path}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stderr
    wide = OmegaConf.load(CONFIGS / "wide.yaml")
    names = [k for k, v in wide.items() if not v._target_.endswith(".Curriculum")]  # the curriculum is no term
    lines = r.stdout.splitlines()[1:]
    listed = {line.split()[0] for line in lines if line and not line.startswith((" ", "[", "curriculum:"))}
    assert listed == set(names)
    assert any(line.startswith("curriculum: width") and "terrain" in line for line in lines)
    results = json.loads((tmp_path / "results.json").read_text())
    assert list(results["terms"]) == names
    assert results["curriculum"]["terms"] == ["terrain"]
    kp = results["terms"]["kp"]["params"]["actuator/.*/kp"]
    assert len(kp["elements"]) == 12 and kp["low_abs"][0] == pytest.approx([12.0 * 0.7])
    assert (tmp_path / "dr_samples.png").stat().st_size > 0
