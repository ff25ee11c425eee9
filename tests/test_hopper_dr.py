"""The seed's hopper and its DR experiment: physics truth, the delta models, statistics over seeds, the app."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from robots.errors import UserError
from transfer.apps.hopper_dr import DRSetup, run_experiment, run_seed, run_seeds
from transfer.delta_models import LinearDeltaModel, Persistence, one_step_error, recursive_error, rollout
from transfer.hopper_contact import (
    IgnoresTerrain,
    SwitchedDeltaModel,
    terrain_rollout,
    touchdown_windows,
    window_error,
)
from transfer.hopper_model import HopperParams, energy_j, simulate, sine_batch
from transfer.terrain import SineTerrain

P = HopperParams()
PUBLISHED = {"narrow_error_m": 0.3298, "wide_error_m": 0.2982}
# 700 steps: every start of the source ranges touches down (the longest first flight is ~630 steps)
TINY = DRSetup(narrow_traj=4, wide_terrains=2, wide_traj_per_terrain=2, steps=700, target_steps=100,
               eval_traj=2, horizon=100, stride=50, contact_horizon=300, contact_stride=50)
TINY_CLI = ["source.narrow_traj=4", "source.wide_terrains=2", "source.wide_traj_per_terrain=2", "source.steps=700",
            "target.steps=100", "target.eval_traj=2", "target.horizon=100", "target.stride=50",
            "target.contact_horizon=300", "target.contact_stride=50"]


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
    assert c["single_run"]["narrow_error_m"] != a["single_run"]["narrow_error_m"]
    assert c["single_run"]["narrow_error_m"] == a["narrow_error_m_per_seed"][1]  # seed 4 is a's second seed
    assert c["single_run"]["contact_wide_error_m"] == a["contact_wide_error_m_per_seed"][1]


def test_batched_seeds_equal_one_seed_at_a_time():
    batch = run_seeds(TINY, [5, 6, 7])
    for run in batch:
        alone = run_seed(TINY, run.seed)
        assert alone.rollout_error_m == run.rollout_error_m and alone.contact_error_m == run.contact_error_m
        np.testing.assert_array_equal(alone.truth.states, run.truth.states)
        for m, model in alone.contact_models.items():
            np.testing.assert_array_equal(model.stance, run.contact_models[m].stance)


def _inside(ci, value):
    return ci[0] <= value <= ci[1]


@pytest.mark.parametrize("prefix", ["", "contact_"])
def test_results_over_seeds_are_consistent_with_the_per_seed_errors(prefix):
    res, head = run_experiment(TINY, 0, 6, PUBLISHED)
    narrow = np.array(res[f"{prefix}narrow_error_m_per_seed"])
    wide = np.array(res[f"{prefix}wide_error_m_per_seed"])
    assert res["seeds"] == len(narrow) == len(wide) == 6 == res[f"{prefix}pairs"]
    assert res["seed_ids"] == list(range(6)) and head.seed == res["seed"] == res["single_run"]["seed"] == 0
    assert res[f"{prefix}narrow_error_m"] == pytest.approx(narrow.mean())
    assert res[f"{prefix}wide_error_m"] == pytest.approx(wide.mean())
    assert res[f"{prefix}wide_minus_narrow_m"] == pytest.approx((wide - narrow).mean())
    assert res[f"{prefix}wide_wins"] == np.count_nonzero(wide < narrow)
    assert res[f"{prefix}wide_wins_share"] == np.mean(wide < narrow)
    for key in ("narrow_error_m", "wide_error_m", "wide_minus_narrow_m", "wide_wins_share"):
        assert _inside(res[f"{prefix}{key}_ci"], res[f"{prefix}{key}"]), key
    untied = wide != narrow
    assert res[f"{prefix}sign_test_p"] == pytest.approx(
        stats.binomtest(int(np.count_nonzero(wide < narrow)), int(untied.sum())).pvalue)
    assert res[f"{prefix}wilcoxon_p"] == pytest.approx(stats.wilcoxon(wide[untied] - narrow[untied]).pvalue)
    one = res["single_run"]
    assert one[f"{prefix}narrow_error_m"] == narrow[0] and one[f"{prefix}wide_error_m"] == wide[0]


def test_contact_protocol_scores_windows_that_touch_down():
    res, head = run_experiment(TINY, 0, 2, PUBLISHED)
    runs = run_seeds(TINY, [0, 1])
    assert res["contact_windows_per_seed"] == [r.contact_windows for r in runs] and all(r.contact_windows for r in runs)
    assert 0.0 < res["contact_stance_fraction"] < 1.0
    persistence = [r.contact_error_m["persistence"] for r in runs]
    assert res["contact_persistence_error_m"] == pytest.approx(np.mean(persistence))
    lin = res["contact_linear"]
    np.testing.assert_array_equal(lin["narrow_error_m_per_seed"], [r.contact_error_m["narrow"] for r in runs])
    assert lin["wide_wins"] == sum(r.contact_error_m["wide"] < r.contact_error_m["narrow"] for r in runs)
    assert set(res["one_step_error_m"]) == {"narrow", "wide", "persistence", "contact_narrow", "contact_wide"}


def test_app_end_to_end_writes_results(tmp_path, capsys):
    from transfer.cli import main

    main(["experiment", "hopper_dr", "seeds=3", *TINY_CLI, f"hydra.run.dir={tmp_path}"])
    res = json.loads((tmp_path / "results.json").read_text())
    for key in ("narrow_error_m", "wide_error_m", "narrow_error_m_ci", "wide_error_m_ci", "wide_wins_share",
                "wide_wins_share_ci", "sign_test_p", "wilcoxon_p", "seeds", "published_narrow_error_m",
                "published_wide_error_m", "narrow_error_m_per_seed", "wide_error_m_per_seed", "single_run",
                "contact_narrow_error_m", "contact_wide_error_m", "contact_narrow_error_m_ci",
                "contact_wide_error_m_ci", "contact_wide_wins_share", "contact_wide_wins_share_ci",
                "contact_sign_test_p", "contact_wilcoxon_p", "one_step_error_m", "one_step_velocity_error_m_s"):
        assert key in res, key
    assert res["published_narrow_error_m"] == 0.3298 and res["seeds"] == 3 and len(res["wide_error_m_per_seed"]) == 3
    assert set(res["one_step_error_m"]["narrow"]) == {"all", "stance", "flight"}
    for png in ("error_vs_horizon.png", "trajectories.png", "seeds.png"):
        assert (tmp_path / png).exists()
    out = capsys.readouterr().out
    assert f"sign test p = {res['sign_test_p']:.3g}" in out and f"{res['contact_wide_wins']:3d}/3" in out
    verdicts = [line for line in out.splitlines() if line.startswith("=>")]
    assert len(verdicts) == 3
    sign_p = (res["sign_test_p"], res["contact_sign_test_p"], res["contact_linear"]["sign_test_p"])
    for line, p in zip(verdicts, sign_p):
        # the printed verdict is the sign test's: a direction only where it rejects at 5 %
        assert ("no difference detected" in line) == (p >= 0.05)


def test_unequal_sources_are_a_one_line_error(tmp_path, capsys):
    from transfer.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["experiment", "hopper_dr", "source.wide_terrains=5", f"hydra.run.dir={tmp_path}"])
    assert exit_.value.code == 1
    assert "same number of transitions" in capsys.readouterr().err
    with pytest.raises(UserError, match="seeds=0"):
        run_experiment(TINY, 0, 0, PUBLISHED)
    for bad in ("seeds=0", "seeds=abc"):
        with pytest.raises(SystemExit):
            main(["experiment", "hopper_dr", bad, f"hydra.run.dir={tmp_path / bad}"])
        assert "seeds=" in capsys.readouterr().err


def test_sources_that_never_touch_down_are_a_user_error():
    short = DRSetup(narrow_traj=2, wide_terrains=1, wide_traj_per_terrain=2, steps=150, target_steps=50,
                    eval_traj=1, horizon=50, stride=50, contact_horizon=50, contact_stride=50)
    with pytest.raises(UserError, match="source.steps=150 may be too short"):
        run_seed(short, 0)


def _flat_grounds(heights):
    """One flat ground per trajectory, at heights[i]."""
    h = np.asarray(heights, dtype=float)
    return lambda x: np.broadcast_to(h, np.shape(x)).copy()


def test_switched_model_recovers_the_hopper_on_flat_grounds():
    # on flat ground with no liftoff margin the simulator's mode is exactly the model's z <= h,
    # and both laws are affine in [z, ż, h, 1]: the fit recovers them
    p = HopperParams(liftoff_margin_m=0.0)
    h = np.linspace(-0.2, 0.2, 6)
    roll = simulate(_flat_grounds(h), np.linspace(0.3, 0.6, 6), np.linspace(3.0, 5.5, 6), 1200, p)
    heights = np.broadcast_to(h[:, None], roll.x.shape)
    assert 0.1 < roll.contact.mean() < 0.9
    s, s_next = roll.states[:, :-1].reshape(-1, 2), roll.states[:, 1:].reshape(-1, 2)
    model = SwitchedDeltaModel.fit(s, s_next, heights[:, :-1].reshape(-1))
    dt, k, b, g = p.dt_s, p.stiffness_n_m / p.mass_kg, p.damping_n_s_m / p.mass_kg, p.gravity_m_s2
    np.testing.assert_allclose(model.flight, [[0, 0], [dt, 0], [0, 0], [0, -g * dt]], atol=1e-10)
    np.testing.assert_allclose(model.stance, [[0, -k * dt], [dt, -b * dt], [0, k * dt], [0, -g * dt]],
                               atol=1e-10)
    pred = terrain_rollout(model, roll.states[:, 0], heights[:, :-1])
    np.testing.assert_allclose(pred, roll.states, atol=1e-8)
    # a perfect model scores ~0 on the contact windows; persistence scores the hand-computed drift
    chosen = touchdown_windows(roll.contact, 200, 100)
    assert window_error(model, roll.states, heights, chosen, 200, 100) < 1e-8
    traj, start = np.nonzero(chosen)
    j = start * 100
    hand = np.mean([np.abs(roll.states[i, s0 + 1:s0 + 201, 0] - roll.states[i, s0, 0]).mean()
                    for i, s0 in zip(traj, j)])
    assert window_error(IgnoresTerrain(Persistence()), roll.states, heights, chosen, 200, 100) == pytest.approx(hand)


def test_switched_model_needs_both_modes():
    roll = simulate(flat(-10.0), np.linspace(0.3, 0.6, 3), np.full(3, 3.0), 200)
    s, s_next, _ = roll.transitions()
    with pytest.raises(ValueError, match="0 stance transitions"):
        SwitchedDeltaModel.fit(s, s_next, np.full(len(s), -10.0))
    with pytest.raises(ValueError, match="heights"):
        SwitchedDeltaModel.fit(s, s_next, np.zeros(3))


def test_touchdown_windows_pick_the_windows_that_land():
    contact = np.zeros((2, 10), dtype=bool)
    contact[0, 4:7] = True   # touchdown at transition 4
    contact[1, :3] = True    # in stance from the start: a touchdown at 0, none later
    chosen = touchdown_windows(contact, horizon=3, stride=2)  # starts 0, 2, 4, 6 (windows j .. j + 2)
    np.testing.assert_array_equal(chosen, [[False, True, True, False], [True, False, False, False]])
    with pytest.raises(ValueError, match="horizon 11"):
        touchdown_windows(contact, horizon=11, stride=1)
    assert math.isnan(window_error(IgnoresTerrain(Persistence()), np.zeros((2, 11, 2)), np.zeros((2, 11)),
                                   np.zeros((2, 4), dtype=bool), 3, 2))
