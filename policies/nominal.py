"""The walking criterion: on the nominal robot, flat ground, does it walk without falling?

    ev = evaluate_nominal(graph, make_controller, episodes=20, duration_s=20.0, seed=0)
    ev["success_rate"], ev["speed_cm_s"]

An episode succeeds when the robot does not fall for `duration_s` and its forward speed
is at least `min_speed_cm_s` (7.2 cm/s: the Learning Locomotion Phase III metric).
Episodes differ by the targets' seeded initial-state perturbation. `params` (the `set=`
of `s2r train`) is applied to every episode: "nominal" is then the user's robot.
"""

from __future__ import annotations

from transfer.episodes import measured_mean, run_episode, summarize
from transfer.parameter_set import ParameterSet
from transfer.sim import Sim
from transfer.targets import Perturbation, perturb_initial_state

WALK_SPEED_CM_S = 7.2


def evaluate_nominal(graph, make_controller, episodes: int, duration_s: float, seed: int,
                     min_speed_cm_s: float = WALK_SPEED_CM_S, params: ParameterSet | None = None) -> dict:
    sim = Sim(graph, episodes, seed=seed + 12345, reset_hooks=[perturb_initial_state(Perturbation())])
    if params:
        sim.apply(params)
    controller = make_controller(graph, sim.model)
    m = summarize(run_episode(sim, controller, duration_s))
    ok = ~m["fell"] & (m["speed_cm_s"] >= min_speed_cm_s)
    return {"success_rate": float(ok.mean()), "speed_cm_s": measured_mean(m["speed_cm_s"]),
            "falls": int(m["fell"].sum()), "diverged": int(m["diverged"].sum()), "episodes": episodes}
