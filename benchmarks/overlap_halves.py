"""Does stepping two half-size envs from two threads hide the env's Python work on 2 cores?

    python benchmarks/overlap_halves.py                      # LittleDog, 512 envs, flat, dr=none
    python benchmarks/overlap_halves.py --envs 512 --steps 24 --repeats 8

The question behind `s2r bench train`'s collection/raw ratio: `LocomotionEnv.step`'s own
work (set-points, observations, rewards, resets) runs while the physics threads wait, and
`Batch.step` releases the GIL. Two arms, the same policy (`alg.act` of one rsl_rl runner on
all observations at once), alternating every repeat so that both see the same machine:

- `one`: one env of all the environments on one `Batch` of 2 physics threads (how training runs);
- `halves`: two envs of half as many, one `Batch` of 1 thread each, their `step` called from
  two Python threads: while one thread is in its physics, the other's Python work runs.

Prints env steps/s of both and the ratio halves / one (median of the paired repeats): above
1 the split pays, by that factor on the collection. Nothing in the framework changes; this
measures the design before building it into the env.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from policies.train_job import build_env
from policies.training import make_runner, quiet, train_cfg
from robots.graph import load_robot
from transfer.config_nodes import to_dict

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def _one(env, act, steps: int) -> float:
    obs = env.get_observations()
    start = time.perf_counter()
    for _ in range(steps):
        obs, *_ = env.step(act(obs))
    return env.num_envs * steps / (time.perf_counter() - start)


def _halves(envs, act, steps: int, pool: ThreadPoolExecutor) -> float:
    a, b = envs
    obs = (a.get_observations(), b.get_observations())
    start = time.perf_counter()
    for _ in range(steps):
        actions = act(torch.cat(obs, dim=0))
        later = pool.submit(b.step, actions[a.num_envs:])
        first = a.step(actions[: a.num_envs])
        obs = (first[0], later.result()[0])
    return (a.num_envs + b.num_envs) * steps / (time.perf_counter() - start)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="littledog")
    ap.add_argument("--envs", type=int, default=512)
    ap.add_argument("--steps", type=int, default=24, help="env steps per repeat and arm (one PPO iteration's)")
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.envs % 2:
        raise SystemExit("--envs must be even (two halves)")
    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=str(CONFIGS), version_base=None):
        cfg = compose("bench_train", overrides=[f"robot={args.robot}", f"num_envs={args.envs}", "nthread=2",
                                                f"seed={args.seed}"])
        half = compose("bench_train", overrides=[f"robot={args.robot}", f"num_envs={args.envs // 2}", "nthread=1"])
    graph = load_robot(args.robot)
    one = build_env(cfg, graph, args.seed)
    halves = (build_env(half, graph, args.seed), build_env(half, graph, args.seed + 1))
    with tempfile.TemporaryDirectory() as tmp:
        runner = make_runner(one, train_cfg(cfg), Path(tmp), graph.name, "none", to_dict(cfg.task))  # bench_train: dr=none
        with quiet(Path(tmp)), torch.inference_mode(), ThreadPoolExecutor(max_workers=1) as pool:
            act = runner.alg.act
            arms = [("one", lambda: _one(one, act, args.steps)),
                    ("halves", lambda: _halves(halves, act, args.steps, pool))]
            for _, arm in arms:  # warm up
                arm()
            rates: dict[str, list[float]] = {"one": [], "halves": []}
            for k in range(args.repeats):
                for name, arm in arms[:: 1 if k % 2 == 0 else -1]:
                    rates[name].append(arm())
    paired = [h / o for h, o in zip(rates["halves"], rates["one"])]
    print(f"{graph.name}, {args.envs} envs, {args.steps} steps x {args.repeats} repeats per arm:")
    print(f"  one env, 2 physics threads   {statistics.median(rates['one']):9.0f} env steps/s")
    print(f"  two halves from two threads  {statistics.median(rates['halves']):9.0f} env steps/s")
    print(f"  halves / one = {statistics.median(paired):.3f} (median of {len(paired)} pairs, "
          f"{min(paired):.3f}-{max(paired):.3f})")


if __name__ == "__main__":
    main()
