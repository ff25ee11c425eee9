"""What the Foxglove 3D channels (transfer.log_3d) cost a recording: `s2r rollout`'s loop with them on and off.

    .venv/bin/python benchmarks/bench_foxglove.py                    # 1 member x 8 episodes x 10 s
    .venv/bin/python benchmarks/bench_foxglove.py --members 4 --repeats 5

The loop is `s2r rollout robot=littledog controller=trot target=littledog_b`'s: per member
of the target, one Sim of `--episodes` environments on its board, recorded by
`transfer.recorder.record` into a LogWriter. Three writers: none (a writer that drops
every row: the simulation and controller alone), the log without the 3D channels
(`foxglove_3d=False`) and with them. Runs alternate, median of `--repeats`, as wall time
and as the process's CPU time (all its threads), which other jobs on a shared machine
disturb less; the time spent inside the 3D code (scene, attachments, transforms) and
inside the writer's methods is also summed by wrapping them. The writer's share (its
time over the rest of the same run) is what the log adds to the recording's thread,
measured within each run, so the machine's speed drifting between runs (±15 % on the
2-core machine) does not enter it.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import hydra.utils
import numpy as np
from omegaconf import OmegaConf

from robots.graph import load_robot
from transfer import log_3d
from transfer.logs import LogWriter
from transfer.recorder import columns, episode_meta, record, with_touch_sensors
from transfer.sim import Sim
from transfer.targets import Target, perturb_initial_state

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


class NullWriter:
    """Takes a recording's rows and drops them: the cost of the simulation alone."""

    wants_models = False

    def __init__(self) -> None:
        self.n = 0

    def begin_episode(self, meta, recording=None, columns=None) -> int:
        self.n += 1
        return self.n - 1

    def rows_per_block(self, control_dt_s: float) -> int:
        return max(1, int(round(1.0 / control_dt_s)))

    def add_model(self, episode, model) -> None:
        pass

    def append(self, episode, signals, poses=None) -> None:
        pass

    def end_episode(self, episode) -> None:
        pass


def rollout(target: Target, episodes: int, seconds: float, writer) -> None:
    graph = load_robot("littledog")
    for k, member in enumerate(target.members):
        variant = with_touch_sensors(member.robot_variant(graph))
        sim = Sim(variant, episodes, terrain=member.terrain, seed=k, reset_hooks=[perturb_initial_state(target.perturbation)])
        if member.values:
            sim.apply(member.pset)
        controller = hydra.utils.instantiate(OmegaConf.load(CONFIGS / "controller" / "trot.yaml"), graph=variant,
                                             model=sim.model)
        ids = [writer.begin_episode(episode_meta(sim, variant, member.name, member.values, target.name, "trot", 0, e),
                                    {"env": e}, columns(sim.model)) for e in range(episodes)]
        record(sim, controller, int(round(seconds / sim.dt)), writer, ids, {"qpos_std": 0.0, "qvel_std": 0.0},
               np.random.default_rng(k))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1, help="the first N members of littledog_b")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--compression", default="lz4", help="the logs' chunk compression: lz4 (the default), zstd, none")
    args = parser.parse_args()
    full = Target.from_config(OmegaConf.load(CONFIGS / "target" / "littledog_b.yaml"))
    target = Target(full.name, full.robot, full.members[: args.members], perturbation=full.perturbation)
    inside = [0.0]  # in the 3D code
    in_writer = [0.0]  # in LogWriter's methods: all the log adds to the recording's thread

    def timed(fn, acc):
        def wrapper(*a, **k):
            start = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                acc[0] += time.perf_counter() - start
        return wrapper

    log_3d.Scene3D.__init__ = timed(log_3d.Scene3D.__init__, inside)  # type: ignore[method-assign]
    log_3d.Scene3D.add_episode = timed(log_3d.Scene3D.add_episode, inside)  # type: ignore[method-assign]
    log_3d.Scene3D.write = timed(log_3d.Scene3D.write, inside)  # type: ignore[method-assign]
    for method in ("begin_episode", "add_model", "append", "end_episode", "close"):
        setattr(LogWriter, method, timed(getattr(LogWriter, method), in_writer))
    times: dict[str, list[float]] = defaultdict(list)
    cpu: dict[str, list[float]] = defaultdict(list)
    sizes: dict[str, float] = {}
    in_3d: list[float] = []
    writer_share: dict[str, list[float]] = defaultdict(list)  # time in the writer / time outside it, per run
    with tempfile.TemporaryDirectory() as tmp:
        with LogWriter(Path(tmp) / "warm.mcap") as w:  # imports and first compiles, outside the timings
            rollout(target, 1, 0.1, w)
        for r in range(args.repeats):
            for name in ("simulation only", "log, 3D off", "log, 3D on"):
                path = Path(tmp) / f"{r}.mcap"
                inside[0] = in_writer[0] = 0.0
                start, start_cpu = time.perf_counter(), time.process_time()
                if name == "simulation only":
                    rollout(target, args.episodes, args.seconds, NullWriter())
                else:
                    with LogWriter(path, foxglove_3d=name.endswith("on"), overwrite=True,
                                   compression=args.compression) as w:
                        rollout(target, args.episodes, args.seconds, w)
                    sizes[name] = path.stat().st_size / 1e6
                times[name].append(time.perf_counter() - start)
                if name != "simulation only":
                    writer_share[name].append(in_writer[0] / (times[name][-1] - in_writer[0]))
                cpu[name].append(time.process_time() - start_cpu)
                if name.endswith("on"):
                    in_3d.append(inside[0])
    print(f"littledog trot, {len(target.members)} member(s) x {args.episodes} episodes x {args.seconds:g} s, "
          f"{args.compression} chunks, median of {args.repeats}")
    print(f"{'writer':18s} {'wall s':>8s} {'vs sim':>8s} {'vs 3D off':>10s} {'CPU s':>8s} {'vs sim':>8s} "
          f"{'vs 3D off':>10s} {'file MB':>8s}")
    for name in times:
        cols = []
        for series in (times, cpu):
            med, sim, off = (statistics.median(series[k]) for k in (name, "simulation only", "log, 3D off"))
            cols.append(f"{med:8.2f} {100 * (med / sim - 1):+7.1f}% {100 * (med / off - 1):+9.1f}%")
        size = f"{sizes[name]:8.2f}" if name in sizes else f"{'-':>8s}"
        print(f"{name:18s} {' '.join(cols)} {size}")
    spent, sim = statistics.median(in_3d), statistics.median(times["simulation only"])
    print(f"wall time inside the 3D code: {spent:.2f} s = {100 * spent / sim:.1f}% of the simulation alone")
    for name, shares in writer_share.items():
        print(f"{name}: time inside LogWriter / the rest of the same run {100 * statistics.median(shares):+.1f}% "
              f"(runs {', '.join(f'{100 * x:.1f}' for x in shares)})")


if __name__ == "__main__":
    main()
