"""robots.importer: URDF and MJCF robots in, runnable robot folders out.

Fixtures are inline: a small URDF quadruped with the defects real files have (a
massless moving dummy link, a zero-inertia sensor link, a package:// STL, a .dae
collision mesh), a small MJCF quadruped with its own actuators, keyframe and floor,
and solo12 from example-robot-data when it is installed.
"""

from __future__ import annotations

import logging
import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from robots.dynamics_check import check_dynamics, check_limits
from robots.errors import UserError
from robots.graph import load_robot
from robots.import_fixes import example_robot_data_dir
from robots.importer import import_robot

LEGS = {"FL": (0.15, 0.08), "FR": (0.15, -0.08), "HL": (-0.15, 0.08), "HR": (-0.15, -0.08)}


def _box_stl(path: Path, half: tuple[float, float, float]) -> None:
    """A binary STL of a box centred at the origin: 12 triangles."""
    hx, hy, hz = half
    v = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    faces = [
        (0, 1, 3),
        (0, 3, 2),
        (4, 6, 7),
        (4, 7, 5),
        (0, 4, 5),
        (0, 5, 1),
        (2, 3, 7),
        (2, 7, 6),
        (0, 2, 6),
        (0, 6, 4),
        (1, 5, 7),
        (1, 7, 3),
    ]
    data = bytearray(b"\0" * 80 + struct.pack("<I", len(faces)))
    for f in faces:
        a, b, c = v[list(f)]
        n = np.cross(b - a, c - a)
        data += struct.pack("<12fH", *(n / np.linalg.norm(n)), *a, *b, *c, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(data))


def _inertial(mass: float, inertia: float, xyz: str = "0 0 0") -> str:
    i = inertia
    return (
        f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/>'
        f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _leg(p: str, x: float, y: float) -> str:
    return f"""
  <joint name="{p}_abd" type="revolute"><parent link="base"/><child link="{p}_hip"/>
    <origin xyz="{x} {y} 0"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="4" velocity="20"/></joint>
  <link name="{p}_hip">{_inertial(0, 0)}</link>
  <joint name="{p}_flex" type="revolute"><parent link="{p}_hip"/><child link="{p}_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="4" velocity="20"/></joint>
  <link name="{p}_thigh">{_inertial(0.15, 2e-4, "0 0 -0.06")}
    <collision><origin xyz="0 0 -0.06"/><geometry><cylinder radius="0.012" length="0.12"/></geometry></collision></link>
  <joint name="{p}_knee" type="revolute"><parent link="{p}_thigh"/><child link="{p}_shank"/>
    <origin xyz="0 0 -0.12"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="-0.2" effort="4" velocity="20"/></joint>
  <link name="{p}_shank">{_inertial(0.08, 1e-4, "0 0 -0.06")}
    <collision><origin xyz="0 0 -0.06"/><geometry><cylinder radius="0.008" length="0.12"/></geometry></collision></link>
  <joint name="{p}_foot_fixed" type="fixed"><parent link="{p}_shank"/><child link="{p}_foot"/>
    <origin xyz="0 0 -0.12"/></joint>
  <link name="{p}_foot">{_inertial(0.01, 1e-6)}
    <collision><geometry><sphere radius="0.015"/></geometry></collision></link>"""


def _urdf(root: Path) -> Path:
    """testbot/urdf/testbot.urdf; its base mesh is package://testbot/meshes/base.stl."""
    _box_stl(root / "testbot" / "meshes" / "base.stl", (0.2, 0.1, 0.04))
    legs = "".join(_leg(p, x, y) for p, (x, y) in LEGS.items())
    text = f"""<?xml version="1.0"?>
<robot name="testbot">
  <link name="base">{_inertial(2.0, 0.01)}
    <visual><geometry><mesh filename="package://testbot/meshes/base.dae"/></geometry></visual>
    <collision><geometry><mesh filename="package://testbot/meshes/base.stl"/></geometry></collision></link>
  <joint name="imu_joint" type="fixed"><parent link="base"/><child link="imu"/></joint>
  <link name="imu">{_inertial(0.01, 0)}
    <collision><geometry><mesh filename="package://testbot/meshes/imu.dae"/></geometry></collision></link>
{legs}
</robot>"""
    path = root / "testbot" / "urdf" / "testbot.urdf"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


MJCF = """<mujoco model="mjbot">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="torso" pos="0 0 0.3">
      <freejoint/>
      <geom type="box" size="0.2 0.1 0.04" mass="2"/>
      {legs}
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
  <keyframe><key name="home" qpos="{qpos}"/></keyframe>
</mujoco>"""
MJCF_LEG = """<body name="{p}_thigh" pos="{x} {y} 0">
        <joint name="{p}_flex" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.012" mass="0.15"/>
        <body name="{p}_shank" pos="0 0 -0.12">
          <joint name="{p}_knee" axis="0 1 0" range="-2.5 -0.2"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.12" size="0.008" mass="0.08"/>
          <geom name="{p}_foot" type="sphere" pos="0 0 -0.12" size="0.015" mass="0.01"/>
        </body>
      </body>"""


def _stand(graph, gains: bool = True, seconds: float = 1.0) -> tuple[float, float, float]:
    """(initial base z, final base z, largest tilt [rad]) holding the nominal pose."""
    model = graph.compile()
    if not gains:
        model.actuator_gainprm[:, 0] = 0.0
        model.actuator_biasprm[:, 1:3] = 0.0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    for a in range(model.nu):
        data.ctrl[a] = data.qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]]
    z0, tilt = data.qpos[2], 0.0
    while data.time < seconds:
        mujoco.mj_step(model, data)
        tilt = max(tilt, float(np.arccos(np.clip(data.xmat[1][8], -1, 1))))
    assert np.all(np.isfinite(data.qpos))
    return float(z0), float(data.qpos[2]), tilt


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def test_urdf_with_defects_imports_and_stands(tmp_path, caplog, rng):
    source = _urdf(tmp_path / "src")
    with caplog.at_level(logging.WARNING):
        folder = import_robot(source, "testbot", dest_root=tmp_path / "out")
    log = caplog.text
    assert "link 'imu': inertia [0. 0. 0.] is not positive definite" in log and "set to 1e-06·I" in log
    assert "link 'FL_hip' is massless but moves" in log
    assert "mesh imu.dae: MuJoCo cannot read .dae meshes; dropped its 1 geom(s) on imu" in log
    assert (folder / "meshes" / "base.stl").is_file() and (folder / "model.xml").is_file()
    config = tmp_path / "out" / "configs" / "robot" / "testbot.yaml"
    assert "name: testbot" in config.read_text() and str(source) in config.read_text()

    mujoco.MjModel.from_xml_path(str(folder / "model.xml"))  # stand-alone
    graph = load_robot(folder / "robot.yaml")
    assert graph.meta.floating_base and graph.meta.base_body == "base"
    assert graph.meta.feet == ("FL_foot", "FR_foot", "HL_foot", "HR_foot")
    model = graph.compile()
    assert check_limits(model, graph.nominal_qpos(model)) == []
    assert check_dynamics(graph.robot_spec(), 10, rng=rng).ok(1e-6)
    act = graph.joint("FL_knee").actuator
    assert act.torque_limit_nm == 4.0 and act.velocity_limit_rad_s == 20.0
    assert act.kp == pytest.approx(act.kd * 20, rel=0.01)
    # no armature in a URDF: each hinge gets a reflected rotor inertia of 4e-4 s² x 4 N·m, so
    # implicit PD damping stays small next to the knee's inertia (else the stance feet slide)
    assert all(graph.joint(f"{p}_{j}").actuator.armature == pytest.approx(1.6e-3)
               for p in LEGS for j in ("abd", "flex", "knee"))
    assert "no armature: reflected rotor inertia set to" in (folder / "robot.yaml").read_text()
    knee = model.jnt_dofadr[model.joint("FL_knee").id]
    assert model.dof_armature[knee] == pytest.approx(1.6e-3)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    mujoco.mj_forward(model, data)
    mass_matrix = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass_matrix)
    assert model.opt.timestep * act.kd / mass_matrix[knee, knee] < 1.0

    # the feet touch the ground in the nominal pose, under the hips
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("nominal").id)
    mujoco.mj_kinematics(model, data)
    for foot, (x, _) in zip(graph.meta.feet, LEGS.values(), strict=True):
        pos = data.geom_xpos[model.geom(foot).id]
        assert pos[2] == pytest.approx(0.015, abs=2e-4) and pos[0] == pytest.approx(x, abs=0.01)

    z0, z, tilt = _stand(graph)
    assert z > 0.8 * z0 and tilt < 0.1
    z0, z, _ = _stand(graph, gains=False)
    assert z < 0.7 * z0


def test_feet_flag_and_fixed_base(tmp_path):
    source = _urdf(tmp_path / "src")
    folder = import_robot(source, "bot", dest_root=tmp_path, feet=["FL_shank", "FR_foot"])
    meta = yaml.safe_load((folder / "robot.yaml").read_text())
    assert meta["feet"] == ["FL_shank_foot", "FR_foot"]  # a link's geom gets a stable name
    folder = import_robot(source, "arm", dest_root=tmp_path, floating=False, foot_pattern="none")
    graph = load_robot(folder / "robot.yaml")
    assert not graph.meta.floating_base and graph.meta.feet == ()
    assert all(j.type != "free" for j in graph.joints)


def test_mjcf_keeps_keyframe_and_gains(tmp_path, rng):
    legs = "".join(MJCF_LEG.format(p=p, x=x, y=y) for p, (x, y) in LEGS.items())
    acts = "".join(
        f'<position name="{p}_{j}" joint="{p}_{j}" kp="12" kv="0.3" forcerange="-3 3"/>'
        for p in LEGS
        for j in ("flex", "knee")
    )
    qpos = "0 0 0.25 1 0 0 0 " + " ".join("0.6 -1.2" for _ in LEGS)
    source = tmp_path / "mjbot.xml"
    source.write_text(MJCF.format(legs=legs, actuators=acts, qpos=qpos))
    folder = import_robot(source, "mjbot", dest_root=tmp_path / "out")
    graph = load_robot(folder / "robot.yaml")
    assert graph.meta.feet == ("FL_foot", "FR_foot", "HL_foot", "HR_foot")
    assert graph.meta.nominal_angle("HR_knee") == -1.2 and graph.meta.nominal_angle("FL_flex") == 0.6
    act = graph.joint("FL_knee").actuator
    assert (act.kp, act.kd, act.torque_limit_nm) == (12.0, 0.3, 3.0)
    assert act.armature == pytest.approx(4e-4 * 3.0)  # none authored: the default
    model = graph.compile()  # the source's floor and actuators are gone: no name clashes
    assert [model.geom(g).name for g in range(model.ngeom) if model.geom_bodyid[g] == 0] == ["terrain"]
    assert model.nu == 8 and check_limits(model, graph.nominal_qpos(model)) == []
    assert check_dynamics(graph.robot_spec(), 10, rng=rng).ok(1e-6)
    z0, z, tilt = _stand(graph)
    assert z > 0.8 * z0 and tilt < 0.1


def test_solo12_from_example_robot_data(tmp_path, rng):
    erd = example_robot_data_dir()
    source = erd / "robots" / "solo_description" / "robots" / "solo12.urdf" if erd else None
    if source is None or not source.is_file():
        pytest.skip("example-robot-data is not installed")
    folder = import_robot(source, "solo12", dest_root=tmp_path)
    graph = load_robot(folder / "robot.yaml")
    assert graph.meta.feet == ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
    report = check_dynamics(graph.robot_spec(), 20, rng=rng)
    assert report.ok(1e-6), report.summary_lines()
    model = graph.compile()
    assert check_limits(model, graph.nominal_qpos(model)) == []
    z0, z, tilt = _stand(graph)
    assert z > 0.9 * z0 and tilt < 0.05
    # its URDF's 1000 N·m effort limits are placeholders: the limit and gains come from its weight
    text = (folder / "robot.yaml").read_text()
    assert "taken for placeholders" in text
    assert all(a.torque_limit_nm < 5.0 and a.kp < 20.0 for a in graph.meta.actuators)
    # the shank meshes around the feet do not stand on the ground; the feet do
    shanks = [g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name.endswith("LOWER_LEG")
              and model.geom(g).name not in graph.meta.feet and model.geom_contype[g] + model.geom_conaffinity[g] > 0]
    assert shanks == [] and all(model.geom(f).conaffinity == 1 for f in graph.meta.feet)
    assert "- trot" in (tmp_path / "configs" / "controller" / "solo12.yaml").read_text()  # legs the trot drives
    names = [model.geom(g).name for g in range(model.ngeom)]
    assert all(names) and len(set(names)) == len(names)  # every geom a Param: geom/.*/friction reaches all


def test_authored_armature_is_kept(tmp_path):
    legs = "".join(MJCF_LEG.format(p=p, x=x, y=y) for p, (x, y) in LEGS.items())
    legs = legs.replace('axis="0 1 0"', 'axis="0 1 0" armature="0.002"')
    qpos = "0 0 0.25 1 0 0 0 " + " ".join("0.6 -1.2" for _ in LEGS)
    source = tmp_path / "mjbot.xml"
    source.write_text(MJCF.format(legs=legs, actuators="", qpos=qpos))
    graph = load_robot(import_robot(source, "mjbot", dest_root=tmp_path / "out") / "robot.yaml")
    assert all(a.armature == 0.002 for a in graph.meta.actuators)


def _error(source: Path, **kwargs) -> str:
    with pytest.raises(UserError) as info:
        import_robot(source, kwargs.pop("name", "bot"), **kwargs)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_bad_input_is_a_one_line_user_error(tmp_path):
    assert "no such file" in _error(tmp_path / "missing.urdf", dest_root=tmp_path)
    (tmp_path / "notes.txt").write_text("hello")
    assert "not a URDF or MJCF file" in _error(tmp_path / "notes.txt", dest_root=tmp_path)
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'></robot>")
    assert "not well-formed XML" in _error(tmp_path / "broken.urdf", dest_root=tmp_path)
    (tmp_path / "other.xml").write_text("<sdf version='1.6'/>")
    assert "neither <robot> (URDF) nor <mujoco> (MJCF)" in _error(tmp_path / "other.xml", dest_root=tmp_path)
    source = _urdf(tmp_path / "src")
    assert "robot name" in _error(source, name="my robot", dest_root=tmp_path)
    message = _error(source, dest_root=tmp_path, foot_pattern="paw")
    assert "no foot links or geoms match 'paw'" in message and "feet=[...]" in message
    assert "did you mean 'FL_foot'" in _error(source, dest_root=tmp_path, feet=["FL_fot"])
    (source.parents[1] / "meshes" / "base.stl").unlink()
    assert "mesh 'package://testbot/meshes/base.stl' not found" in _error(source, dest_root=tmp_path)
    assert not (tmp_path / "bot").exists()


def test_existing_target_needs_overwrite(tmp_path):
    source = _urdf(tmp_path / "src")
    import_robot(source, "bot", dest_root=tmp_path)
    message = _error(source, dest_root=tmp_path)
    assert "already exists" in message and "overwrite=True" in message
    import_robot(source, "bot", dest_root=tmp_path, overwrite=True)
    assert (tmp_path / "bot" / "robot.yaml").is_file()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
