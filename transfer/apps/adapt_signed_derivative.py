"""`s2r adapt signed_derivative`: adapt the LittleDog step-up maneuver to a target, trial by trial.

    s2r adapt signed_derivative robot=littledog target=littledog_payload member=payload_0.5kg_front
    s2r adapt signed_derivative target=littledog_extrap member=payload_front sd.step_size=1e-3

The target (its member `member`, default the first) stands in for the real robot: its
Params and actuator overrides are applied to the robot of the step-up maneuver
(`transfer.adapt.step_climb`; the member's terrain is not used, the maneuver brings its
own step); `set=` goes on top of the member's Params (it wins). Each trial starts from the target's seeded initial-state perturbation; the
policy u = θᵀφ starts at θ = `theta0` and is updated after every trial by the
signed-derivative rule (`transfer.adapt.signed_derivative`) from that trial's states
only. Prints one line per trial, then trials to the first success and the success rate
of the 20 trials after it.

results.json: `trials_to_first_success` (1-based number of the first successful trial;
null if none within `max_trials`), `failures_before_first_success`,
`success_rate_next20`, the final θ by feature, and per-trial `trials` (success, cost, θ).
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError, did_you_mean
from robots.graph import load_robot
from transfer.adapt.signed_derivative import SignedDerivative, search
from transfer.adapt.step_climb import FEATURES, StepClimb
from transfer.apps.common import hydra_app
from transfer.config_nodes import parameter_set, set_values
from transfer.sim import Sim, read_set
from transfer.targets import Target, perturb_initial_state

log = logging.getLogger(__name__)
NEXT = 20


@hydra_app("adapt_signed_derivative")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target).with_set(set_values(cfg))
    target.check_robot(graph.name)
    names = [m.name for m in target.members]
    if cfg.member is not None and cfg.member not in names:
        raise UserError(f"member={cfg.member}: not in target {target.name}{did_you_mean(str(cfg.member), names)}; "
                        f"members: {', '.join(names)}")
    member = target.members[names.index(cfg.member) if cfg.member is not None else 0]
    climb = hydra.utils.instantiate(cfg.maneuver)
    assert isinstance(climb, StepClimb)
    variant = member.robot_variant(graph)
    model = climb.world(variant)
    sim = Sim(variant, 1, nthread=1, seed=cfg.seed, models=[model],
              reset_hooks=[perturb_initial_state(target.perturbation)])
    if member.values:
        sim.apply(member.pset)
    sign = np.asarray(OmegaConf.to_container(cfg.sd.sign), float).reshape(len(FEATURES) - 1, 1)
    sd = SignedDerivative(sign, float(cfg.sd.step_size), cfg.sd.horizon)

    def trial(theta: np.ndarray):
        t = climb.run(sim, lambda phi: float(phi @ theta[:, 0]))
        return t.success, t.features, climb.cost_gradient(t.states), t.active, float(t.costs[t.active].sum())

    theta0 = np.asarray(OmegaConf.to_container(cfg.sd.theta0), float).reshape(len(FEATURES), 1)
    print(f"signed-derivative search: {graph.name} step-up ({climb.step_height_m * 100:g} cm) on "
          f"{target.name}/{member.name}, S = {sign.ravel().tolist()}, alpha = {sd.step_size:g}")
    result = search(trial, sd, theta0, cfg.max_trials, NEXT)
    for i, (ok, cost, th) in enumerate(zip(result.success, result.cost, result.theta)):
        print(f"trial {i + 1:3d}  {'success' if ok else 'failure'}  cost {cost:8.4f}  theta "
              + " ".join(f"{v:+.4f}" for v in th.ravel()))
    first = result.first_success
    rate = result.success_rate_after(NEXT)
    print(f"trials to first success: {first if first is not None else 'none within ' + str(cfg.max_trials)}; "
          f"success rate of the next {NEXT}: {'-' if rate is None else f'{100 * rate:.0f}%'}")
    final = result.theta[-1].ravel() if result.theta else theta0.ravel()
    return {
        "robot": graph.name, "target": target.name, "member": member.name, "maneuver": OmegaConf.to_container(cfg.maneuver),
        "trials_to_first_success": first, "failures_before_first_success": None if first is None else first - 1,
        "success_rate_next20": rate, "trials_run": len(result.success),
        "set": read_set(sim, parameter_set(cfg)),
        "theta": dict(zip(FEATURES, final.tolist())),
        "trials": [{"trial": i + 1, "success": ok, "cost": c, "theta": th.ravel().tolist()}
                   for i, (ok, c, th) in enumerate(zip(result.success, result.cost, result.theta))],
    }
