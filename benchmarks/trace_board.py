"""Trace one episode of a controller on a target member: where it stops and what hits the board.

    python benchmarks/trace_board.py --member steps_8.0                      # controller=terrain_trot, littledog_b
    python benchmarks/trace_board.py --member gap_6.4 --run outputs/perceptive/tt_s0 --every 0.5
    python benchmarks/trace_board.py --member logs_6.4 --target littledog_b --nominal --from-s 15
    python benchmarks/trace_board.py --member barrier_8.0 --controller terrain_crawl controller.gait.period_s=0.8

One environment, the member's board and Params (`--nominal`: the board on the nominal robot),
the target's start perturbation, the eval's episode runner. Prints, every `--every` seconds
from `--from-s`: the base's x [m], height [m] and pitch [deg, nose up > 0], each foot's x and
its height over the ground under it, and the ground there [m]; then, per second, the contacts
of every robot geom but the feet with the board (summed over its control steps; none within
`NEAR_FOOT_M` of a foot: a shin's lower end). A trunk or thigh on the board is the body
striking an edge the legs did not lift it over.
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from robots.graph import load_robot
from robots.legs import Legs
from transfer.episodes import run_episode, summarize
from transfer.evaluate import member_model
from transfer.methods import Method
from transfer.sim import Sim
from transfer.spatial import quat_to_mat
from transfer.targets import Target, perturb_initial_state

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
NEAR_FOOT_M = 0.02
"""Contacts this close to a foot's centre are the foot's shin end, not the body striking the board [m]."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", default="littledog_b", help="configs/target/<name>.yaml")
    ap.add_argument("--member", required=True)
    ap.add_argument("--controller", default="terrain_trot", help="configs/controller/<name>.yaml (default: the trot on the map)")
    ap.add_argument("--run", default=None, help="a training run: its deployed policy instead of the controller")
    ap.add_argument("--seconds", type=float, default=None, help="episode length [s] (default: the target's)")
    ap.add_argument("--every", type=float, default=0.5, help="trace period [s]")
    ap.add_argument("--from-s", type=float, default=0.0, help="trace from this time [s]")
    ap.add_argument("--nominal", action="store_true", help="the board on the nominal robot (drop the target's Params)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("overrides", nargs="*", help="config overrides of the controller (controller.gait.period_s=1.0)")
    a = ap.parse_args()

    raw = OmegaConf.to_container(OmegaConf.load(CONFIGS / "target" / f"{a.target}.yaml"))
    if a.nominal:
        raw.pop("set", None)
    target = Target.from_config(raw)
    members = {m.name: m for m in target.members}
    if a.member not in members:
        raise SystemExit(f"member {a.member!r} is not in {a.target}: one of {', '.join(members)}")
    member = members[a.member]
    graph = load_robot(target.robot or "littledog")
    variant = member.robot_variant(graph)
    sim = Sim(variant, 1, terrain=[member.terrain], models=[member_model(variant, member)], nthread=1,
              seed=a.seed, reset_hooks=[perturb_initial_state(target.perturbation)])
    if a.run:
        from policies.deploy import policy

        controller = policy(variant, sim.model, run=a.run, command_speed_cm_s=target.command_speed_cm_s)
    else:
        with initialize_config_dir(config_dir=str(CONFIGS), version_base=None):
            node = compose("eval", overrides=[f"controller={a.controller}", *a.overrides]).controller
        controller = Method.from_controller_config(node).make_controller(variant, sim.model)
    model = sim.model
    feet = [model.geom(name).id for name in Legs.from_model(variant, model).names]
    board = model.geom("terrain").id
    geom_xpos = sim.batch.bind("geom_xpos")
    every = max(1, int(round(a.every / sim.dt)))
    touches: collections.Counter = collections.Counter()

    def after(k: int) -> None:
        m0, d0 = sim.data(0)
        t = float(sim.time[0])
        for c in d0.contact[: d0.ncon]:
            pair = {int(c.geom1), int(c.geom2)}
            if board in pair and not pair & set(feet):
                # a shin's lower end sits beside its foot and touches flat ground too: not counted
                if np.min(np.linalg.norm(d0.geom_xpos[feet] - c.pos, axis=1)) < NEAR_FOOT_M:
                    continue
                other = (pair - {board}).pop()
                touches[(int(t), m0.geom(other).name)] += 1
        if k % every or t < a.from_s:
            return
        q = sim.qpos[0]
        pitch = np.degrees(np.arcsin(np.clip(quat_to_mat(q[None, 3:7])[0, 2, 0], -1.0, 1.0)))  # body x's rise
        p = geom_xpos[0, feet]
        ground = sim.ground_height(p[None, :, 0], p[None, :, 1])[0]
        print(f"t {t:5.1f}  x {q[0]:6.3f}  z {q[2]:5.3f}  pitch {pitch:5.1f}  feet x {np.round(p[:, 0], 3)}  "
              f"over ground {np.round(p[:, 2] - ground, 3)}  ground {np.round(ground, 3)}")

    ep = run_episode(sim, controller, a.seconds or target.duration_s, after_step=after)
    by_second: dict[int, dict[str, int]] = collections.defaultdict(dict)
    for (second, geom), n in sorted(touches.items()):
        by_second[second][geom] = n
    print("contacts with the board (summed over control steps), feet excluded:")
    for second in sorted(by_second):
        print(f"  {second:3d} s  {by_second[second]}")
    goal = member.success_distance(target.success_distance_m)
    m = summarize(ep, goal)  # as s2r eval scores it
    print(f"walked {m['distance_m'][0]:.2f} of {goal:.2f} m, {'crossed' if m['crossed'][0] else 'not crossed'}"
          f"{', fell' if m['fell'][0] else ''}")


if __name__ == "__main__":
    main()
