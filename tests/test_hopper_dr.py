"""The seed's hopper and its DR experiment: physics truth, the delta model, the app end to end."""

import json

import numpy as np
import pytest

from robots.errors import UserError
from transfer.apps.hopper_dr import DRSetup, run_experiment
from transfer.delta_models import LinearDeltaModel, Persistence, one_step_error, recursive_error, rollout
from transfer.hopper_model import HopperParams, energy_j, simulate, sine_batch
from transfer.terrain import SineTerrain

P = HopperParams()
PUBLISHED = {"narrow_error_m": 0.3298, "wide_error_m": 0.2982}
TINY = DRSetup(narrow_traj=4, wide_terrains=2, wide_traj_per_terrain=2, steps=300, target_steps=100,
               eval_traj=2, horizon=100, stride=50)


def flat(height):
    return lambda x: np.full_like(x, height)


def test_flight_is_the_parabola():
    z0, v0, n = 1.0, 2.0, 300
    roll = simulate(flat(-10.0), z0, v0, n)
    assert not roll.contact.any()
    t = P.dt_s * np.arange(n + 1)
    z, v = roll.states[0, :, 0], roll.states[0, :, 1]
    np.testing.assert_allclose(v, v0 - P.gravity_m_s2 * t, atol=1e-12)
    # forward Euler: z_n = z0 + v0 t_n − g dt² n(n−1)/2, which sits g dt t / 2 above the parabola
    np.testing.assert_allclose(z, z0 + v0 * t - 0.5 * P.gravity_m_s2 * t * (t - P.dt_s), atol=1e-12)
    lead = z - (z0 + v0 * t - 0.5 * P.gravity_m_s2 * t**2)
    np.testing.assert_allclose(lead, 0.5 * P.gravity_m_s2 * P.dt_s * t, atol=1e-12)


def test_resting_state_sits_mg_over_k_below_the_terrain():
    h = 0.1
    roll = simulate(flat(h), h - P.rest_offset_m, 0.0, 500)
    assert roll.contact.all()
    np.testing.assert_allclose(roll.states[0, :, 0], h - 0.04905, atol=1e-12)
    np.testing.assert_allclose(roll.states[0, :, 1], 0.0, atol=1e-12)


def test_stance_dissipates_and_a_dropped_hopper_comes_to_rest():
    roll = simulate(flat(0.0), 0.5, -3.0, 20000)
    c, s = roll.contact[0], roll.states[0]
    touchdowns = np.flatnonzero(np.diff(c.astype(int)) == 1) + 1
    liftoffs = np.flatnonzero(np.diff(c.astype(int)) == -1) + 1
    assert len(touchdowns) >= 2 and len(liftoffs) >= 2
    for td, lo in zip(touchdowns, liftoffs):  # energy out of each stance < energy into it
        assert energy_j(s[lo], 0.0, True) < energy_j(s[td], 0.0, True)
    speeds_in = -s[touchdowns, 1]
    assert np.all(np.diff(speeds_in) < 0)  # no actuation: each hop lands slower
    np.testing.assert_allclose(s[-1], [-P.rest_offset_m, 0.0], atol=1e-9)
    assert c[-1]


def test_touchdown_needs_descent_and_liftoff_needs_the_margin():
    # below the ground but rising: no touchdown until the velocity turns
    roll = simulate(flat(0.0), -0.01, 0.5, 200)
    z, v = roll.states[0, :-1, 0], roll.states[0, :-1, 1]
    first = np.argmax(roll.contact[0])
    assert not roll.contact[0, :first].any() and first > 0
    assert z[0] <= 0.0 and v[0] > 0.0  # starts under the ground, rising: flight
    assert np.all((z[:first] > 0.0) | (v[:first] > 0.0)) and z[first] <= 0.0 and v[first] <= 0.0
    # from a hop: stance while z <= h(x_c) + 1e-3, flight from the first step above it
    roll = simulate(SineTerrain(), 0.5, 3.0, 1500)
    c, z = roll.contact[0], roll.states[0, :-1, 0]
    td = np.argmax(c)
    lo = td + np.argmax(~c[td:])
    assert lo > td and z[td] <= SineTerrain()(roll.x[0, td])
    h_c = SineTerrain()(roll.x[0, td])
    assert np.all(z[td + 1:lo] <= h_c + P.liftoff_margin_m) and z[lo] > h_c + P.liftoff_margin_m


def test_contact_point_is_frozen_at_touchdown():
    slope = lambda x: 0.2 * x - 0.3  # noqa: E731
    roll = simulate(slope, 0.2, 0.0, 600)
    c = roll.contact[0]
    td = np.argmax(c)
    lo = td + np.argmax(~c[td:])
    x_c = roll.x[0, td]
    np.testing.assert_array_equal(roll.contact_x[0, td:lo], x_c)
    z, v = roll.states[0, td:lo, 0], roll.states[0, td:lo, 1]
    a = (roll.states[0, td + 1:lo + 1, 1] - v) / P.dt_s
    expect = -P.gravity_m_s2 - (P.stiffness_n_m * (z - slope(x_c)) + P.damping_n_s_m * v) / P.mass_kg
    np.testing.assert_allclose(a, expect, atol=1e-9)


def test_batched_terrains_equal_one_simulation_each():
    terrains = [SineTerrain(), SineTerrain(0.06, 0.03, 5.0, 1.7)]
    z0, vz0 = np.array([0.4, 0.55]), np.array([3.2, 5.0])
    both = simulate(sine_batch(terrains), z0, vz0, 800)
    for i, t in enumerate(terrains):
        one = simulate(t, z0[i], vz0[i], 800)
        np.testing.assert_array_equal(both.states[i], one.states[0])
        np.testing.assert_array_equal(both.contact[i], one.contact[0])


def test_least_squares_recovers_a_known_linear_system():
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(4, 3)) * 0.1
    s = rng.normal(size=(200, 3))
    model = LinearDeltaModel.fit(s, s + np.c_[s, np.ones(200)] @ theta)
    np.testing.assert_allclose(model.theta, theta, atol=1e-12)
    # pure flight is linear: Δz = dt ż, Δż = −g dt
    roll = simulate(flat(-10.0), np.linspace(0.3, 0.6, 5), np.linspace(3, 5.5, 5), 400)
    s, s_next, _ = roll.transitions()
    np.testing.assert_allclose(LinearDeltaModel.fit(s, s_next).theta,
                               [[0.0, 0.0], [P.dt_s, 0.0], [0.0, -P.gravity_m_s2 * P.dt_s]], atol=1e-10)
    with pytest.raises(ValueError, match="must both be"):
        LinearDeltaModel.fit(s, s_next[:-1])


def test_recursive_error_starts_at_one_step_error_and_grows():
    roll = simulate(sine_batch([SineTerrain()] * 4), np.linspace(0.3, 0.6, 4), np.linspace(3, 5.5, 4), 1500)
    model = LinearDeltaModel.fit(*roll.transitions()[:2])
    curve = recursive_error(model, roll.states, horizon=300, stride=100)
    starts = roll.states[:, 0:1201:100]  # every start with 300 true states after it
    nexts = roll.states[:, 1:1202:100]
    np.testing.assert_allclose(curve[0], one_step_error(model, starts.reshape(-1, 2), nexts.reshape(-1, 2)))
    assert np.all(curve.mean(axis=0) >= curve[0]) and curve[-1, 0] > 100 * curve[0, 0]
    np.testing.assert_array_equal(rollout(Persistence(), roll.states[:, 0], 5)[:, -1], roll.states[:, 0])


def test_same_seed_same_results_and_seeds_differ():
    a, _ = run_experiment(TINY, 3, 2, PUBLISHED)
    b, _ = run_experiment(TINY, 3, 2, PUBLISHED)
    assert json.dumps(a, default=str) == json.dumps(b, default=str)
    c, _ = run_experiment(TINY, 4, 1, PUBLISHED)
    assert c["narrow_error_m"] != a["narrow_error_m"]
    assert c["narrow_error_m"] == a["narrow_error_m_per_seed"][1]  # seed 4 is a's second seed


def test_app_end_to_end_writes_results(tmp_path):
    from transfer.cli import main

    main(["experiment", "hopper_dr", "num_seeds=2", "source.narrow_traj=4", "source.wide_terrains=2",
          "source.wide_traj_per_terrain=2", "source.steps=300", "target.steps=100", "target.eval_traj=2",
          "target.horizon=100", "target.stride=50", f"hydra.run.dir={tmp_path}"])
    res = json.loads((tmp_path / "results.json").read_text())
    for key in ("narrow_error_m", "wide_error_m", "published_narrow_error_m", "published_wide_error_m",
                "narrow_error_m_per_seed", "wide_error_m_per_seed", "fraction_wide_better",
                "one_step_error_m", "one_step_velocity_error_m_s"):
        assert key in res
    assert res["published_narrow_error_m"] == 0.3298 and len(res["wide_error_m_per_seed"]) == 2
    assert set(res["one_step_error_m"]["narrow"]) == {"all", "stance", "flight"}
    assert (tmp_path / "error_vs_horizon.png").exists() and (tmp_path / "trajectories.png").exists()


def test_unequal_sources_are_a_one_line_error(tmp_path, capsys):
    from transfer.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["experiment", "hopper_dr", "source.wide_terrains=5", f"hydra.run.dir={tmp_path}"])
    assert exit_.value.code == 1
    assert "same number of transitions" in capsys.readouterr().err
    with pytest.raises(UserError, match="num_seeds=0"):
        run_experiment(TINY, 0, 0, PUBLISHED)
