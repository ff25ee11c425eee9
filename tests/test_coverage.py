"""Coverage diagnostic and targets: constructed cases with known answers."""

import numpy as np
import pytest

from robots.errors import UserError
from robots.graph import load_robot
from transfer.coverage import coverage
from transfer.dr import build_dr
from transfer.targets import Target

DR_MASS = {"trunk_mass": {"_target_": "transfer.dr.ParamTerm", "param": "body/trunk/mass",
                          "low": 0.9, "high": 1.1, "mode": "scale"}}


def _target(members):
    return Target.from_config({"name": "t", "robot": "littledog", "members": members})


@pytest.fixture(scope="module")
def graph():
    return load_robot("littledog")


def test_values_outside_the_support_are_listed_and_inside_ones_are_not(graph):
    target = _target({"inside": {"set": {"body/trunk/mass": "*1.05"}},
                      "outside": {"set": {"body/trunk/mass": "*1.5"}}})
    cov = coverage(graph, target, build_dr(DR_MASS))
    assert [(o[0], o[1], o[2]) for o in cov.outside] == [("outside", "body/trunk/mass", "trunk")]
    member, _, _, value, (lo, hi) = cov.outside[0]
    assert value == pytest.approx(3.0) and (lo, hi) == pytest.approx((1.8, 2.2))


def test_effects_the_dr_never_varies_are_listed(graph):
    target = _target({"dc": {"actuators": {"kind": "dcmotor"}},
                      "damped": {"set": {"joint/.*_knee/damping": 0.05}},
                      "mass": {"set": {"body/trunk/mass": 2.0}}})
    cov = coverage(graph, target, build_dr(DR_MASS))
    what = dict(cov.not_randomized)
    assert "dc" in what and "dcmotor" in what["dc"]
    assert what["damped"] == "joint/.*_knee/damping"
    assert "mass" not in what


def test_tv_is_small_for_a_target_spread_like_the_source_and_one_when_disjoint(graph):
    spread = {f"m{i}": {"set": {"body/trunk/mass": f"*{0.9 + 0.2 * (i + 0.5) / 40}"}} for i in range(40)}
    disjoint = {f"m{i}": {"set": {"body/trunk/mass": f"*{1.5 + 0.01 * i}"}} for i in range(5)}
    dr = build_dr(DR_MASS)
    close = coverage(graph, _target(spread), dr).tv_per_param["trunk_mass (body/trunk/mass)"]
    far = coverage(graph, _target(disjoint), dr).tv_per_param["trunk_mass (body/trunk/mass)"]
    assert close < 0.1
    assert far == pytest.approx(1.0)
    assert coverage(graph, _target(disjoint), dr).tv_bounds == pytest.approx((1.0, 1.0))


def test_target_config_typos_and_wrong_robot_are_one_line_errors(graph):
    with pytest.raises(UserError, match="did you mean 'members'"):
        Target.from_config({"name": "t", "robot": "littledog", "membres": {}})
    with pytest.raises(UserError, match="did you mean 'terrain'"):
        _target({"a": {"terain": {"kind": "rocks"}}})
    with pytest.raises(UserError, match="is for robot 'littledog', not 'hopper'"):
        _target({"a": {}}).check_robot("hopper")


def test_members_default_board_size_and_success_distance():
    t = Target.from_config({"name": "t", "board_size_m": [2.5, 1.0],
                            "members": {"r": {"terrain": {"kind": "rocks", "height_cm": 6.4, "seed": 1}}, "f": {}}})
    rocks, flat = t.members
    assert rocks.terrain.size_m == (2.5, 1.0)
    # start 0.5 m from the back edge, goal 10 cm before the far edge
    assert rocks.success_distance(None) == pytest.approx(2.5 - 0.5 - 0.1)
    assert flat.terrain is None and flat.success_distance(2.0) == 2.0


def test_perturbation_makes_episodes_differ_but_is_seeded(graph):
    from transfer.sim import Sim
    from transfer.targets import Perturbation, perturb_initial_state

    def initial(seed):
        sim = Sim(graph, 3, nthread=1, seed=seed, reset_hooks=[perturb_initial_state(Perturbation())])
        sim.reset()
        return sim.qpos.copy()

    a, b = initial(0), initial(0)
    assert np.array_equal(a, b)
    assert not np.allclose(a[0], a[1])
    quat = a[:, 3:7]
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)
