"""Defaults that scale: targets, boards and DR carried from LittleDog to robots of other sizes.

Synthetic walkers (tests/test_legs.py) of known leg length stand in for new robots; the
command-line cases run `s2r` as a user does, on a robot folder in a temporary user dir.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf
from test_legs import write_robot

from robots.graph import load_robot
from transfer.dr import build_dr
from transfer.robot_defaults import dr_for, target_for
from transfer.scale import RobotScale
from transfer.targets import Target
from transfer.terrain import TerrainSpec, generate

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _config(group: str, name: str) -> dict:
    out = OmegaConf.to_container(OmegaConf.load(CONFIGS / group / f"{name}.yaml"))
    assert isinstance(out, dict)
    return out


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    """A quadruped with legs 4 times LittleDog's (0.3 + 0.3 m)."""
    return load_robot(write_robot(tmp_path_factory.mktemp("robots"), 4, 0.3, 0.3))


def test_littledog_is_its_own_scale():
    assert RobotScale.of(load_robot("littledog")) == RobotScale(1.0, 1.0)


def test_generated_target_scales_with_leg_length(big, littledog):
    k = RobotScale.of(big).length
    assert k == pytest.approx(4.0, rel=1e-3)
    template = _config("target", "littledog_b")
    out = target_for(big, template, littledog)
    target = Target.from_config(out)
    ref = Target.from_config(template)
    assert target.name == "walker4_b" and target.robot == "walker4" and len(target.members) == len(ref.members)
    for member, orig in zip(target.members, ref.members, strict=True):
        assert member.terrain.kind == orig.terrain.kind and member.terrain.seed == orig.terrain.seed
        assert member.terrain.height_cm == pytest.approx(k * orig.terrain.height_cm, abs=0.05)
        assert member.terrain.size_m == pytest.approx(tuple(k * v for v in orig.terrain.size_m), abs=1e-3)
        assert member.name == f"{orig.terrain.kind}_{member.terrain.height_cm:.1f}"
        # the same relative changes, and LittleDog's trunk is the walker's base
        assert member.values["actuator/.*/kp"] == "*0.85" and member.values["body/base/mass"] == "*1.15"
        assert member.values["actuator/.*/delay"] == 0.01  # a delay is a time: it stays
    assert target.command_speed_cm_s == pytest.approx(ref.command_speed_cm_s * np.sqrt(k), rel=1e-3)


def test_any_littledog_target_is_a_template(big, littledog):
    """target=<robot>_actuators from littledog_actuators: actuator overrides carry by their unit."""
    s = RobotScale.of(big)
    out = target_for(big, _config("target", "littledog_actuators"), littledog)
    assert out["name"] == "walker4_actuators"
    friction = out["members"]["dcmotor_friction"]["actuators"]
    assert friction["kind"] == "dcmotor" and friction["frictionloss"] == pytest.approx(0.03 * s.mass * s.length, rel=1e-4)
    assert out["members"]["delay_20ms"]["set"]["actuator/.*/delay"] == 0.02
    Target.from_config(out)


def test_a_scaled_board_is_littledogs_board_stretched():
    small = TerrainSpec("rocks", 8.0, 1001, (2.5, 1.0))
    big = TerrainSpec("rocks", 8.0 * 3, 1001, (2.5 * 3, 1.0 * 3), resolution_m=0.02 * 3, scale=3.0)
    assert big.start_x == pytest.approx(3 * small.start_x) and big.course_start_x == pytest.approx(3 * small.course_start_x)
    np.testing.assert_allclose(generate(big), 3 * generate(small), atol=1e-12)


def test_dr_absolute_amounts_scale_by_their_unit(big, littledog):
    wide = _config("dr", "wide")
    s = RobotScale.of(big)
    plain, scaled = build_dr(wide), build_dr(wide, scale=s)
    assert scaled.terms["kp"] == plain.terms["kp"]  # relative
    np.testing.assert_allclose(scaled.terms["com"].bounds()[1], s.length * np.asarray(plain.terms["com"].bounds()[1]))
    assert scaled.terms["joint_frictionloss"].high == pytest.approx(s.mass * s.length * plain.terms["joint_frictionloss"].high)
    assert scaled.terms["push"].impulse_n_s == pytest.approx(s.mass * plain.terms["push"].impulse_n_s)
    assert scaled.terms["delay"] == plain.terms["delay"]  # seconds stay seconds
    assert scaled.terms["terrain"].heights_cm == pytest.approx([s.length * h for h in plain.terms["terrain"].heights_cm])
    assert scaled.terms["terrain"].sample_boards(1, np.random.default_rng(0))[0].scale == pytest.approx(s.length)
    assert build_dr(wide, scale=RobotScale.of(littledog)).terms == plain.terms  # LittleDog: unchanged
    build_dr(wide, big.compile(), s)  # and the scaled DR fits the walker


def test_generated_dr_names_the_robots_base_and_legs(big, littledog):
    out = dr_for(big, _config("dr", "littledog"), littledog)
    assert out["base_mass"]["param"] == "body/base/mass" and out["push"]["body"] == "base"
    legs = out["link_mass"]["body"].split("|")
    assert sorted(legs) == sorted(b.name for b in big.bodies if b.name != "base")
    build_dr(out, big.compile(), RobotScale.of(big))  # it builds and fits


# --- the command line --------------------------------------------------------------------------


def _user_robot(root: Path, legs: int = 4, edit=None) -> str:
    path = write_robot(root / "user_robots", legs)
    if edit is not None:
        meta = yaml.safe_load(path.read_text())
        edit(meta)
        path.write_text(yaml.safe_dump(meta))
    name = path.parent.name
    for group, text in (("robot", f"name: {name}\n"), ("controller", "defaults:\n  - trot\n")):
        (root / "user_robots" / "configs" / group).mkdir(parents=True, exist_ok=True)
        (root / "user_robots" / "configs" / group / f"{name}.yaml").write_text(text)
    return name


def s2r(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots")}
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
def test_eval_of_a_new_robot_uses_its_generated_target(tmp_path):
    name = _user_robot(tmp_path)
    res = s2r("eval", f"robot={name}", "episodes=1", "target.duration_s=0.5", "nthread=1", "hydra.run.dir=out",
              cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    generated = yaml.safe_load((tmp_path / "user_robots" / ".generated" / "target" / f"{name}_b.yaml").read_text())
    assert generated["robot"] == name and len(generated["members"]) == 24
    rows = yaml.safe_load((tmp_path / "out" / "results.json").read_text())
    assert {r["member"] for r in rows["rows"] if r["member"] != "all"} == set(generated["members"])
    made = s2r("target", "make", name, cwd=tmp_path)
    assert made.returncode == 0, made.stderr[-2000:]
    assert (tmp_path / "user_robots" / "configs" / "target" / f"{name}_b.yaml").is_file()
    again = s2r("target", "make", name, cwd=tmp_path)
    assert again.returncode == 1 and "force=true" in again.stderr


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["run", "controller=trot", "duration_s=0.1", "video=false"],
    ["train", "num_envs=4", "max_iterations=1"],
], ids=["run", "train"])
@pytest.mark.parametrize("lack", ["feet", "actuators"])
def test_a_robot_without_feet_or_actuators_gets_one_line(tmp_path, args, lack):
    def edit(meta):
        if lack == "feet":
            meta["feet"] = []
        else:
            meta["actuators"] = []

    name = _user_robot(tmp_path, edit=edit)
    res = s2r(*args[:1], f"robot={name}", *args[1:], cwd=tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr[-2000:]
    assert lack in lines[0] and "robot.yaml" in lines[0], lines[0]  # what is missing, and where to add it
