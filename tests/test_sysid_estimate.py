"""Estimates: identified.yaml round trip, the DR centred on them, dr=from_sysid end to end."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from omegaconf import OmegaConf

from robots.errors import UserError
from sysid.dr_term import IdentifiedTerm
from sysid.estimate import Estimate, ParamEstimate
from sysid.identifiability import assess
from transfer.dr import build_dr
from transfer.sim import Sim

ESTIMATE = Estimate("littledog", {
    "body/trunk/mass": ParamEstimate("body/trunk/mass", 2.4, (2.38, 2.42), True, prior=(0.5, 8.0), truth=2.4),
    "actuator/.*/kp": ParamEstimate("actuator/.*/kp", 0.9, (0.89, 0.91), True, shared="scale", prior=(0.25, 4.0)),
    "actuator/.*/delay": ParamEstimate("actuator/.*/delay", 0.012, (0.011, 0.013), True, prior=(0.0, 0.04)),
    "geom/.*_foot/friction": ParamEstimate("geom/.*_foot/friction", 1.0, (1.0, 4.0), False, prior=(1.0, 4.0),
                                           note="at a bound of its prior range"),
}, {"method": "trajectory", "runtime_s": 1.5})


def test_yaml_round_trip(tmp_path):
    path = ESTIMATE.to_yaml(tmp_path / "identified.yaml")
    back = Estimate.from_yaml(path)
    assert back.robot == "littledog" and back.report["method"] == "trajectory"
    assert back.params == ESTIMATE.params
    assert ESTIMATE.parameter_set() == {"body/trunk/mass": 2.4, "actuator/.*/kp": "*0.9", "actuator/.*/delay": 0.012}
    with pytest.raises(UserError, match="no such file"):
        Estimate.from_yaml(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("robot: x\n")
    with pytest.raises(UserError, match="not an identified.yaml"):
        Estimate.from_yaml(tmp_path / "bad.yaml")


def test_to_dr_centres_on_the_estimate_with_width_from_the_interval():
    dr = ESTIMATE.to_dr(width=2.0, floor=0.01)
    mass = dr["body_trunk_mass"]
    assert mass["mode"] == "absolute" and not mass["per_element"]
    assert (mass["low"] + mass["high"]) / 2 == pytest.approx(2.4)
    assert mass["high"] - mass["low"] == pytest.approx(4 * 0.02)  # +-2 half-widths
    kp = dr["actuator_kp"]
    assert kp["mode"] == "scale" and kp["low"] == pytest.approx(0.88) and kp["high"] == pytest.approx(0.92)
    delay = dr["actuator_delay"]
    assert delay["low"] == pytest.approx(0.010) and delay["high"] == pytest.approx(0.014)
    assert dr["geom_foot_friction"]["low"] == 1.0 and dr["geom_foot_friction"]["high"] == 4.0  # prior
    assert "geom_foot_friction" not in ESTIMATE.to_dr(unidentified="nominal")
    narrow = ESTIMATE.to_dr(width=0.0, floor=0.01)["body_trunk_mass"]
    assert narrow["high"] - narrow["low"] == pytest.approx(2 * 0.024)  # the 1 % floor


def test_identified_term_builds_a_dr_that_draws_inside_its_bounds(tmp_path, littledog):
    path = ESTIMATE.to_yaml(tmp_path / "identified.yaml")
    cfg = OmegaConf.create({"identified": {"_target_": "sysid.dr_term.IdentifiedTerm", "path": str(path),
                                           "width": 2.0, "floor": 0.01, "unidentified": "prior"}})
    model = littledog.compile()
    dr = build_dr(cfg, model)
    assert set(dr.marginals(model)) == {f"identified:{a}" for a in ESTIMATE.params}
    sim = Sim(littledog, 8, nthread=1, seed=0, reset_hooks=dr.reset_hooks())
    mass = sim.read("body/trunk/mass")[:, 0, 0]
    assert np.all((mass >= 2.36) & (mass <= 2.44)) and np.ptp(mass) > 0
    assert np.allclose(sim.read("actuator/.*/kp")[:, :, 0] / 12.0, sim.read("actuator/.*/kp")[:, :1, 0] / 12.0)
    with pytest.raises(UserError, match="dr.identified: dr=from_sysid needs sysid_result=PATH"):
        build_dr(OmegaConf.create({"identified": {"_target_": "sysid.dr_term.IdentifiedTerm", "path": None}}))
    with pytest.raises(UserError, match="unidentified='never'"):
        IdentifiedTerm(str(path), unidentified="never")


def test_dr_show_from_sysid_on_the_command_line(tmp_path):
    path = ESTIMATE.to_yaml(tmp_path / "identified.yaml")
    run = subprocess.run(
        [sys.executable, "-m", "transfer.cli", "dr", "show", "robot=littledog", "dr=from_sysid",
         f"sysid_result={path}", "plot=false", f"hydra.run.dir={tmp_path / 'run'}"],
        capture_output=True, text=True, timeout=120, env={**os.environ, "S2R_ROBOTS": str(tmp_path / "none")})
    assert run.returncode == 0, run.stderr
    assert "identified" in run.stdout and "body/trunk/mass" in run.stdout and "2.36" in run.stdout
    missing = subprocess.run(
        [sys.executable, "-m", "transfer.cli", "dr", "show", "robot=littledog", "dr=from_sysid", "plot=false",
         f"hydra.run.dir={tmp_path / 'run2'}"], capture_output=True, text=True, timeout=120)
    assert missing.returncode == 1
    assert missing.stderr.strip().splitlines() == [
        "s2r: error: dr.identified: dr=from_sysid needs sysid_result=PATH, the identified.yaml that s2r sysid wrote"]


def test_flags_from_the_jacobian():
    """Confounded columns, a dead column and a wide interval are flagged; a clean one is not."""
    rng = np.random.default_rng(0)
    base = rng.standard_normal((400, 1))
    jac = np.hstack([base * 50, base * 100 + 1e-9 * rng.standard_normal((400, 1)), np.zeros((400, 1)),
                     rng.standard_normal((400, 1)) * 0.1, rng.standard_normal((400, 1)) * 300])
    r = rng.standard_normal(400)
    x, lo, hi = np.ones(5), np.zeros(5), np.full(5, 4.0)
    names = ["a", "b", "dead", "wide", "clean"]
    v = assess(jac, r, x, lo, hi, names, np.ones(5), clusters=np.repeat(np.arange(20), 20), rel_ci=0.05)
    assert [x.identifiable for x in v] == [False, False, False, False, True]
    assert v[0].note == "confounded with b" and v[1].note == "confounded with a"
    assert v[2].note == "no logged signal depends on it" and "95% interval" in v[3].note


def test_the_perceptive_sysid_dr_is_the_estimate_with_the_perception_errors_and_terrain_levels(tmp_path, littledog):
    from hydra import compose, initialize_config_dir

    from transfer.apps.common import CONFIG_DIR

    path = ESTIMATE.to_yaml(tmp_path / "identified.yaml")
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("train", overrides=["preset=perceptive", "dr=perceptive_sysid", f"sysid_result={path}"])
    dr = build_dr(cfg.dr, littledog.compile())
    assert set(dr.marginals(littledog.compile())) == {f"identified:{a}" for a in ESTIMATE.params}  # no wide Params
    assert dr.perception() is not None and dr.terrain_levels() is not None and dr.terrain() is None
