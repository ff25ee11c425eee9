"""Params resolve to the MuJoCo fields they claim, round-trip per environment, and
refuse bad addresses with one-line messages; ParameterSet values are taken from nominal.

The expected values come from MuJoCo's named accessors (`model.body(name).mass`, ...)
and from the figures in robot.yaml, not from robots.params itself.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco.batch import Batch

from robots.cli import param_table
from robots.errors import UserError
from robots.params import ATTRS, resolve
from transfer.parameter_set import ParameterSet, Value

_DCMOTOR = mujoco.mjtGain.mjGAIN_DCMOTOR.value


def field_value(model: mujoco.MjModel, kind: str, name: str, attr: str) -> np.ndarray:
    """The value of one element's attribute, read straight from the model."""
    if kind == "body":
        b = model.body(name)
        return {"mass": b.mass, "com": b.ipos, "inertia": b.inertia}[attr]
    if kind == "joint":
        j = model.joint(name)
        dof = j.dofadr[0]
        return {
            "damping": model.dof_damping[dof],
            "frictionloss": model.dof_frictionloss[dof],
            "armature": model.dof_armature[dof],
            "range": j.range,
        }[attr]
    if kind in ("geom", "terrain"):
        g = model.geom(name)
        return {
            "friction": g.friction[0],
            "torsional_friction": g.friction[1],
            "rolling_friction": g.friction[2],
            "solref": g.solref,
            "solimp": g.solimp,
            "stiffness": -g.solref[0],  # direct solref (-k, -b)
            "damping": -g.solref[1],
        }[attr]
    if kind == "actuator":
        a = model.actuator(name)
        gain, bias = a.gainprm, a.biasprm
        dc = a.gaintype[0] == _DCMOTOR
        if attr == "kp":
            return gain[4] if dc else gain[0]
        if attr == "kd":
            return gain[6] if dc else -bias[2]
        if attr == "torque_limit":  # a DC motor's stall torque K·Vmax/R
            return gain[1] * gain[7] / gain[0] if dc else a.forcerange[1]
        if attr == "delay":
            return model.actuator_delay[a.id]
        return a.gear[0]
    return {"gravity": model.opt.gravity, "timestep": model.opt.timestep}[attr]


def addresses(graph) -> list[str]:
    """Every Param `s2r robot show` lists, plus regex ones and the geom attributes it omits."""
    foot = graph.meta.feet[0]
    extra = [f"geom/{foot}/{a}" for a in ATTRS["geom"]] + ["body/.*/mass"]
    return [*param_table(graph), *extra]


def test_every_kind_and_attribute_is_covered(littledog, hopper, biped):
    covered = {(a.split("/")[0], a.split("/")[-1]) for g in (littledog, hopper, biped) for a in addresses(g)}
    assert covered == {(k, a) for k, attrs in ATTRS.items() for a in attrs}


def test_nominal_equals_model_fields(any_robot):
    model = any_robot.compile()
    for address in addresses(any_robot):
        p = resolve(address, model)
        expected = np.array([np.ravel(field_value(model, p.kind, n, p.attr)) for n in p.names])
        assert p.nominal(model).shape == (len(p.names), p.width), address
        np.testing.assert_allclose(p.nominal(model), expected, rtol=1e-12, atol=0, err_msg=address)


def test_nominal_matches_robot_yaml(littledog, hopper, biped):
    dog = littledog.compile()
    assert resolve("actuator/.*_knee/kp", dog).nominal(dog).ravel().tolist() == [12.0] * 4
    assert resolve("actuator/.*_knee/kd", dog).nominal(dog).ravel().tolist() == [0.2] * 4
    assert resolve("actuator/.*_knee/torque_limit", dog).nominal(dog).ravel().tolist() == [1.02] * 4
    assert resolve("joint/.*_knee/armature", dog).nominal(dog).ravel().tolist() == [5e-4] * 4
    assert resolve("body/trunk/mass", dog).nominal(dog).item() == 2.0
    hop = hopper.compile()
    assert resolve("terrain/stiffness", hop).nominal(hop).item() == 200.0
    assert resolve("terrain/damping", hop).nominal(hop).item() == 5.0
    assert resolve("option/timestep", hop).nominal(hop).item() == 0.002
    bip = biped.compile()
    masses = resolve("body/.*/mass", bip)
    assert dict(zip(masses.names, masses.nominal(bip).ravel())) == pytest.approx(
        {"pelvis": 2.0, "L_thigh": 0.3, "L_shin": 0.2, "R_thigh": 0.3, "R_shin": 0.2})
    # DC motor: kp, kd in the controller block, stall torque from K, R and Vmax
    for attr, value in (("kp", 5.0), ("kd", 0.1), ("torque_limit", 2.0)):
        got = resolve(f"actuator/.*_knee_x/{attr}", bip).nominal(bip).ravel()
        np.testing.assert_allclose(got, [value, value], rtol=1e-12)


def test_write_read_round_trips_per_environment(any_robot):
    model = any_robot.compile()
    batch = Batch(model, 3, nthread=1)
    ids = np.array([0, 2])
    for address in addresses(any_robot):
        p = resolve(address, model)
        nominal = p.nominal(model)
        values = nominal[None] * np.array([1.1, 1.3])[:, None, None] + np.array([0.01, 0.02])[:, None, None]
        p.write(batch, values, ids)
        got = p.read(batch)
        np.testing.assert_allclose(got[ids], values, rtol=1e-12, atol=1e-15, err_msg=address)
        np.testing.assert_array_equal(got[1], nominal, err_msg=f"{address}: env 1 was not written")
        np.testing.assert_allclose(p.read(batch, [2])[0], values[1], rtol=1e-12, atol=1e-15)
        copy = model.__copy__()
        p.write_model(copy, values[0])
        np.testing.assert_allclose(p.nominal(copy), values[0], rtol=1e-12, atol=1e-15, err_msg=address)


def _servo_force(model: mujoco.MjModel, actuator: str, error: float) -> float:
    """Actuator force at the nominal pose, at rest, with the set-point `error` [rad] ahead."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    a = model.actuator(actuator).id
    data.ctrl[a] = data.qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]] + error
    mujoco.mj_forward(model, data)
    return float(data.actuator_force[a])


def test_kp_writes_gain_and_bias(biped):
    model = biped.compile()
    batch = Batch(model, 2, nthread=1)
    a = model.actuator("L_knee").id
    resolve("actuator/L_knee/kp", model).write(batch, 7.0, [1])
    gain, bias = batch.expanded("actuator_gainprm"), batch.expanded("actuator_biasprm")
    assert gain[1, a, 0] == 7.0 and bias[1, a, 1] == -7.0
    assert gain[0, a, 0] == 20.0 and bias[0, a, 1] == -20.0
    resolve("actuator/L_knee/kd", model).write(batch, 0.9, [1])
    assert bias[1, a, 2] == -0.9 and gain[1, a, 0] == 7.0
    # physics: a position servo at rest pushes kp·(ctrl - q), below the 3 N·m limit
    for actuator in ("L_knee", "L_knee_x"):  # pd, DC motor
        copy = model.__copy__()
        resolve(f"actuator/{actuator}/kp", copy).write_model(copy, 7.0)
        assert _servo_force(copy, actuator, 0.1) == pytest.approx(0.7, rel=1e-9)


def test_torque_limit_writes_symmetric_forcerange(biped):
    model = biped.compile()
    batch = Batch(model, 2, nthread=1)
    a = model.actuator("R_knee").id
    resolve("actuator/R_knee/torque_limit", model).write(batch, 0.25, [1])
    np.testing.assert_array_equal(batch.expanded("actuator_forcerange")[:, a], [[-3.0, 3.0], [-0.25, 0.25]])
    for actuator in ("R_knee", "R_knee_x"):  # forcerange; a DC motor's drive voltage
        copy = model.__copy__()
        resolve(f"actuator/{actuator}/torque_limit", copy).write_model(copy, 0.25)
        assert _servo_force(copy, actuator, 1.0) == pytest.approx(0.25, rel=1e-9)
        assert _servo_force(copy, actuator, -1.0) == pytest.approx(-0.25, rel=1e-9)


def test_regex_is_a_full_match_and_the_free_joint_is_skipped(biped):
    model = biped.compile()
    assert resolve("joint/.*_knee/damping", model).names == ("L_knee", "R_knee")
    assert resolve("joint/.*_knee.*/damping", model).names == ("L_knee", "L_knee_x", "R_knee", "R_knee_x")
    assert resolve("actuator/L_.*/kp", model).names == ("L_hip", "L_knee", "L_knee_x")
    every = resolve("joint/.*/damping", model).names
    assert "root" not in every and len(every) == model.njnt - 1
    for address, name in (("joint/knee/damping", "knee"), ("joint/root/damping", "root")):
        with pytest.raises(UserError, match=f"no joint matches '{name}'"):
            resolve(address, model)
    # robot.yaml's actuator regexes are full matches too: *_knee_x are the DC motors
    assert model.actuator("L_knee_x").gaintype[0] == _DCMOTOR
    assert model.actuator("L_knee").gaintype[0] == mujoco.mjtGain.mjGAIN_FIXED.value


@pytest.mark.parametrize(
    "robot, address, fragments",
    [
        ("littledog", "bdy/trunk/mass", ["unknown kind 'bdy'", "did you mean 'body'", "valid kinds: body, joint"]),
        ("littledog", "body/trunk/mas", ["no attribute 'mas'", "did you mean 'mass'"]),
        ("littledog", "body/trnk/mass", ["no body matches 'trnk'", "did you mean 'trunk'"]),
        ("littledog", "joint/FL_kne/damping", ["no joint matches 'FL_kne'", "'FL_knee'"]),
        ("littledog", "joint/.*_knee/mass", ["joint has no attribute 'mass'", "damping, frictionloss, armature, range"]),
        ("littledog", "trunk", ["not of the form kind/name_regex/attr", "body/trunk/mass"]),
        ("littledog", "body/trunk", ["missing attribute", "mass, com, inertia"]),
        ("littledog", "body/[/mass", ["bad regex '['"]),
        ("littledog", "terrain/stiffness", ["stiffness_n_m", "geom/terrain/solref"]),
        ("hopper", "actuator/z/kp", ["actuator 'z' is not a servo"]),
        ("hopper", "option/gravty", ["did you mean 'gravity'"]),
    ],
)
def test_bad_addresses_are_one_line_user_errors(robot, address, fragments, request):
    model = request.getfixturevalue(robot).compile()
    with pytest.raises(UserError) as err:
        resolve(address, model)
    message = str(err.value)
    assert "\n" not in message and repr(address) in message
    for fragment in fragments:
        assert fragment in message


# --- Params that would silently do nothing: refuse them, or make them act ---------------
# (each fails today; see the report: the write lands in a field MuJoCo ignores)


def test_torque_limit_of_an_unlimited_actuator_acts_or_is_refused(biped):
    model = biped.compile()  # L_hip: torque_limit_nm 0, so forcelimited is false
    try:
        p = resolve("actuator/L_hip/torque_limit", model)
    except UserError as err:
        assert "L_hip" in str(err)
        return
    p.write_model(model, 0.25)
    assert abs(_servo_force(model, "L_hip", 1.0)) <= 0.25 + 1e-12


def test_range_of_an_unlimited_joint_acts_or_is_refused(hopper):
    model = hopper.compile()  # slide x is limited="false"
    try:
        p = resolve("joint/x/range", model)
    except UserError as err:
        assert "'x'" in str(err)
        return
    p.write_model(model, [-0.1, 0.1])
    data = mujoco.MjData(model)
    data.qpos[model.joint("x").qposadr[0]] = 0.5  # beyond the written range
    mujoco.mj_forward(model, data)
    assert mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT.value in data.efc_type[: data.nefc]


def test_delay_of_an_actuator_without_history_acts_or_is_refused(hopper):
    model = hopper.compile()  # max_delay_s 0: no ctrl history buffer
    try:
        p = resolve("actuator/x/delay", model)
    except UserError as err:
        assert "'x'" in str(err)
        return
    undelayed = _servo_force(model, "x", 0.1)
    p.write_model(model, 0.01)
    assert _servo_force(model, "x", 0.1) != undelayed


# --- ParameterSet values ------------------------------------------------------------


def test_parameter_set_forms_are_absolute_scale_and_offset(littledog):
    model = littledog.compile()
    ps = ParameterSet.from_dict({
        "body/trunk/mass": 3.5,
        "actuator/.*_knee/kp": "*0.5",
        "joint/.*_knee/damping": "+0.02",
        "joint/.*_hip_flex/damping": "-0.005",
        "body/FL_hip/mass": "0.1",  # a number in a string is absolute too
        "option/gravity": [0.0, 0.0, -1.62],
        "body/FL_shin/mass": "x2",
    })
    got = {p.address: v for p, v in ps.resolved(model)}
    assert got["body/trunk/mass"].tolist() == [[3.5]]
    assert got["actuator/.*_knee/kp"].ravel().tolist() == [6.0] * 4
    np.testing.assert_allclose(got["joint/.*_knee/damping"].ravel(), [0.03] * 4, rtol=1e-12)
    np.testing.assert_allclose(got["joint/.*_hip_flex/damping"].ravel(), [0.005] * 4, rtol=1e-12)
    assert got["body/FL_hip/mass"].tolist() == [[0.1]]
    assert got["option/gravity"].tolist() == [[0.0, 0.0, -1.62]]
    assert got["body/FL_shin/mass"].tolist() == [[0.1]]


def test_relative_values_come_from_the_model_given_not_a_running_total(littledog):
    model = littledog.compile()
    ps = ParameterSet.from_dict({"body/trunk/mass": "*1.5", "joint/.*_knee/damping": "+0.01"})
    first, second = ps.resolved(model), ps.resolved(model)
    for (_, a), (_, b) in zip(first, second):
        np.testing.assert_array_equal(a, b)
    assert first[0][1].item() == 3.0


@pytest.mark.parametrize("raw", ["*abc", "abc", "", "*", [1, "a"], {"a": 1}, None, float("nan"), "*nan"])
def test_bad_values_are_user_errors(raw):
    with pytest.raises(UserError) as err:
        ParameterSet.from_dict({"body/trunk/mass": raw})
    message = str(err.value)
    assert "\n" not in message and "body/trunk/mass" in message and repr(raw) in message


def test_value_of_the_wrong_shape_is_a_user_error(littledog):
    ps = ParameterSet.from_dict({"body/trunk/com": [1.0, 2.0]})
    with pytest.raises(UserError, match="does not fit 1 element"):
        ps.resolved(littledog.compile())


def test_value_parse_keeps_the_number():
    assert Value.parse("*1.25", "a").number == 1.25
    assert Value.parse(" +0.5 ", "a").mode == "offset"
    assert Value.parse("-0.5", "a").number == -0.5
