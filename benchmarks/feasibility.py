"""Search a scripted motion on the map for a gait that crosses each board: the measured feasibility check.

    python benchmarks/feasibility.py                                      # every littledog_b board
    python benchmarks/feasibility.py --members barrier_6.4 logs_6.4 --out outputs/feasibility/b.json
    python benchmarks/feasibility.py --controller terrain_crawl --lifts-cm 4 6 --strides 0.8 1.0 1.2 \
        --stance-scales 1.09 1.15 --periods-s 0.8 1.0                    # the crawl: 8-12 cm strides

The motion family is `controller=terrain_trot` (the trot on the map, no levelling) with the
two gait actions of a perceptive policy held constant over an episode: the swing height
(`--lifts-cm`, capped at `TrotPrior.max_lift_factor` times the prior's lift, the policy's own
ceiling) and the stride factor (`--strides`, the policy's range is 0-2), on a grid, for every
stance height (`--stance-scales`, times robot.yaml's: `TrotGait.stance_scale`) and gait
period (`--periods-s`). `--controller terrain_crawl` searches the statically stable crawl on
the map instead (`transfer.controllers.terrain_crawl`, one foot in the air at a time), its
strides factors of its config's 10 cm. Each member runs on its own board and Params (the target's robot,
as `s2r eval` runs it). Stage 1 runs every candidate once, from one seeded start
perturbation each; stage 2 runs the `--confirm` best of them (crossed, then distance) for
`--episodes` perturbed starts each, scored as `s2r eval` scores an episode. A candidate that
crosses shows the board feasible for the model; none crossing shows only that this family
does not cross it, not that no motion does.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from robots.errors import UserError
from robots.graph import load_robot
from transfer.episodes import run_episode, summarize
from transfer.evaluate import member_model
from transfer.methods import Method
from transfer.sim import Sim
from transfer.stats import wilson_interval
from transfer.targets import Target, perturb_initial_state
from transfer.tasks.gait_prior import TrotPrior

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


class HeldGait:
    """The terrain trot with a fixed swing height and stride factor per environment."""

    def __init__(self, trot, lift_scale: np.ndarray, stride_scale: np.ndarray):
        self.trot, self.lift, self.stride = trot, lift_scale, stride_scale

    def attach(self, sim) -> None:
        self.trot.attach(sim)

    def __call__(self, time_s, qpos, qvel):
        return self.trot(time_s, qpos, qvel, stride_scale=self.stride, lift_scale=self.lift)


def trot_for(variant, model, stance_scale: float, period_s: float, controller: str = "terrain_trot",
             extra: tuple[str, ...] = ()):
    """The controller of configs/controller/<controller>.yaml at a stance height and period; extra: more
    overrides of it (`controller.hole_check=true`)."""
    overrides = [f"controller={controller}", f"controller.gait.period_s={period_s}",
                 f"controller.gait.stance_scale={stance_scale}", *extra]
    with initialize_config_dir(config_dir=str(CONFIGS), version_base=None):
        node = compose("eval", overrides=overrides).controller
    return Method.from_controller_config(node).make_controller(variant, model)


def run_candidates(target: Target, member, variant, cands: list[dict], seed: int, nthread: int | None,
                   controller: str = "terrain_trot", extra: tuple[str, ...] = ()) -> list[dict]:
    """One episode per candidate (dicts of stance_scale, period_s, lift_cm, stride), grouped by stance and period."""
    out: list[dict] = [{} for _ in cands]
    goal = member.success_distance(target.success_distance_m)
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(cands):
        groups.setdefault((c["stance_scale"], c["period_s"]), []).append(i)
    model = member_model(variant, member)
    for (stance, period), ids in groups.items():
        n = len(ids)
        sim = Sim(variant, n, terrain=[member.terrain] * n, models=[model] * n, seed=seed, nthread=nthread,
                  reset_hooks=[perturb_initial_state(target.perturbation)])
        trot = trot_for(variant, sim.model, stance, period, controller, extra)
        g = trot.gait
        top_cm = 100.0 * TrotPrior(trot, 0.0).max_lift_factor * g.step_height_m  # the policy's ceiling
        lift_cm = np.array([min(cands[i]["lift_cm"], top_cm) for i in ids])
        stride = np.array([cands[i]["stride"] for i in ids])
        ep = run_episode(sim, HeldGait(trot, lift_cm / 100.0 / g.step_height_m, stride), target.duration_s)
        m = summarize(ep, goal)
        for j, i in enumerate(ids):
            out[i] = {**cands[i], "lift_cm": float(lift_cm[j]), "crossed": bool(m["crossed"][j]),
                      "fell": bool(m["fell"][j]), "distance_m": float(m["distance_m"][j]),
                      "speed_cm_s": float(m["speed_cm_s"][j])}
    return out


def search_member(target: Target, member, variant, grid: list[dict], confirm: int, episodes: int,
                  seed: int, nthread: int | None = None, controller: str = "terrain_trot",
                  extra: tuple[str, ...] = ()) -> dict:
    """Stage 1 over the grid, stage 2 on its best; the member's summary."""
    t0 = time.time()
    first = run_candidates(target, member, variant, grid, seed, nthread, controller, extra)
    ranked = sorted(first, key=lambda r: (r["crossed"], np.nan_to_num(r["distance_m"], nan=-1.0)), reverse=True)
    best = []
    for k, cand in enumerate(ranked[:confirm]):
        keys = {key: cand[key] for key in ("stance_scale", "period_s", "lift_cm", "stride")}
        rows = run_candidates(target, member, variant, [keys] * episodes, seed + 1 + k, nthread, controller, extra)
        wins = sum(r["crossed"] for r in rows)
        lo, hi = wilson_interval(wins, episodes)
        best.append({**keys, "success": wins / episodes, "ci": [lo, hi], "crossed": wins, "episodes": episodes,
                     "fell": sum(r["fell"] for r in rows),
                     "speed_cm_s": float(np.nanmean([r["speed_cm_s"] for r in rows])),
                     "distance_m": float(np.nanmean([r["distance_m"] for r in rows]))})
    best.sort(key=lambda b: (b["success"], b["distance_m"]), reverse=True)
    return {"member": member.name, "board": member.board, "height_cm": member.height_cm,
            "goal_m": member.success_distance(target.success_distance_m),
            "search_crossed": sum(r["crossed"] for r in first), "search_candidates": len(first),
            "best": best, "seconds": time.time() - t0, "search": first}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", default="littledog_b", help="configs/target/<name>.yaml")
    ap.add_argument("--members", nargs="*", default=None, help="members to search (default: all)")
    ap.add_argument("--controller", default="terrain_trot", choices=["terrain_trot", "terrain_crawl"],
                    help="the motion family: the trot on the map, or the crawl on the map")
    ap.add_argument("--override", nargs="*", default=[],
                    help="more controller overrides, e.g. controller.planned_landing=true controller.hole_check=true")
    ap.add_argument("--lifts-cm", nargs="+", type=float, default=[2.5, 4.0, 5.5, 7.0, 8.5])
    ap.add_argument("--strides", nargs="+", type=float, default=[0.5, 1.0, 1.5, 2.0])
    ap.add_argument("--stance-scales", nargs="+", type=float, default=[1.0, 1.09])
    ap.add_argument("--periods-s", nargs="+", type=float, default=[0.3, 0.45])
    ap.add_argument("--confirm", type=int, default=2, help="candidates of stage 1 rerun in stage 2")
    ap.add_argument("--episodes", type=int, default=10, help="perturbed starts per confirmed candidate")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nthread", type=int, default=None, help="MuJoCo threads (default: every core)")
    ap.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    a = ap.parse_args()

    raw = OmegaConf.to_container(OmegaConf.load(CONFIGS / "target" / f"{a.target}.yaml"))
    target = Target.from_config(raw)
    members = {m.name: m for m in target.members}
    names = a.members or list(members)
    unknown = [n for n in names if n not in members]
    if unknown:
        raise SystemExit(f"{', '.join(unknown)}: not in {a.target}; its members: {', '.join(members)}")
    graph = load_robot(target.robot or "littledog")
    grid = [{"stance_scale": s, "period_s": p, "lift_cm": h, "stride": k}
            for s in a.stance_scales for p in a.periods_s for h in a.lifts_cm for k in a.strides]
    results, t0 = [], time.time()
    print(f"{len(grid)} gaits per board, the best {a.confirm} confirmed on {a.episodes} starts each")
    for i, name in enumerate(names):
        member = members[name]
        try:
            r = search_member(target, member, member.robot_variant(graph), grid, a.confirm, a.episodes, a.seed,
                              a.nthread, a.controller, tuple(a.override))
        except UserError as err:
            raise SystemExit(f"feasibility: {err}") from None
        results.append(r)
        b = r["best"][0]
        eta = (time.time() - t0) / (i + 1) * (len(names) - i - 1)
        print(f"{name:13s} search {r['search_crossed']:3d}/{r['search_candidates']} crossed; best "
              f"stance x{b['stance_scale']:g}, period {b['period_s']} s, lift {b['lift_cm']:.1f} cm, stride "
              f"{b['stride']}: {b['crossed']}/{b['episodes']} [{100 * b['ci'][0]:.0f}-{100 * b['ci'][1]:.0f} %], "
              f"{b['fell']} falls, {b['distance_m']:.2f} of {r['goal_m']:.2f} m   ({r['seconds']:.0f} s, ETA {eta:.0f} s)",
              flush=True)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        args = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(a).items()}
        a.out.write_text(json.dumps({"target": a.target, "args": args, "members": results}, indent=1))
        print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
