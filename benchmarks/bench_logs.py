"""Rollout-log encodings side by side: s2r blocks (transfer.logs) vs one JSON message per step.

    .venv/bin/python benchmarks/bench_logs.py                 # 8 episodes x 30 s of LittleDog
    .venv/bin/python benchmarks/bench_logs.py --episodes 4 --seconds 10

The data are real: a standing multisine excitation of LittleDog at 100 Hz (transfer.excitation),
recorded in float64. Each format writes the same episodes and reads them back into numpy
arrays per signal. `steps/s` counts rows (one per control step of one episode); `MB/s`
is the in-memory float64 size of those rows (what a numpy user holds) per second, so the
columns compare formats on the same bytes. Per-step rows are appended one at a time, as a
recorder does; whole-episode rows in one call, as a converter does. Median of `--repeats`.
The JSON baseline uses the plain mcap writer/reader (zstd) with the signals as lists.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from robots.graph import load_robot
from transfer.excitation import ExcitationController
from transfer.logs import LogWriter, read_log, write_log
from transfer.recorder import record, with_touch_sensors
from transfer.rollouts import Episode, EpisodeMeta
from transfer.sim import Sim


def simulate(episodes: int, seconds: float, tmp: Path) -> list[Episode]:
    graph = with_touch_sensors(load_robot("littledog"))
    sim = Sim(graph, episodes, seed=0)
    exc = ExcitationController(graph, sim.model, amplitude_rad=0.05)
    path = tmp / "source.mcap"
    with LogWriter(path, float_dtype=np.float64, view_hz=0) as w:
        ids = [w.begin_episode(EpisodeMeta(robot=graph.name, control_dt_s=sim.dt)) for _ in range(episodes)]
        record(sim, exc, int(round(seconds / sim.dt)), w, ids, {"qpos_std": 0.0, "qvel_std": 0.0},
               np.random.default_rng(0))
    return [Episode(e.meta, {k: v.astype(np.float64) if v.dtype.kind == "f" else v for k, v in e.signals.items()})
            for e in read_log(path).episodes]


def s2r_write(path: Path, eps: list[Episode], per_step: bool, **options) -> None:
    if not per_step:
        write_log(path, eps, overwrite=True, **options)  # each repeat writes the same file again
        return
    with LogWriter(path, overwrite=True, **options) as w:
        ids = [w.begin_episode(e.meta) for e in eps]
        for t in range(max(e.steps for e in eps)):
            for k, e in zip(ids, eps):
                if t < e.steps:
                    w.append(k, {n: v[t : t + 1] for n, v in e.signals.items()})


def json_write(path: Path, eps: list[Episode]) -> None:
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Step", "jsonschema", b'{"type": "object"}')
        for i, e in enumerate(eps):
            cid = w.register_channel(f"/ep{i}", "json", sid)
            for t in range(e.steps):
                msg = {n: v[t].tolist() for n, v in e.signals.items()}
                ns = int(e.signals["time"][t] * 1e9)
                w.add_message(cid, log_time=ns, publish_time=ns, data=json.dumps(msg).encode())
        w.finish()


def json_read(path: Path) -> list[dict[str, np.ndarray]]:
    rows: dict[str, list[dict]] = {}
    with path.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            rows.setdefault(channel.topic, []).append(json.loads(message.data))
    return [{k: np.array([r[k] for r in ep]) for k in ep[0]} for ep in rows.values()]


def timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = Path(tmp_dir)
        eps = simulate(args.episodes, args.seconds, tmp)
        steps = sum(e.steps for e in eps)
        mb = sum(v.astype(np.float64).nbytes for e in eps for v in e.signals.values()) / 1e6
        print(f"{len(eps)} episodes, {steps} steps, {mb:.1f} MB as float64 "
              f"({eps[0].signals['qpos'].shape[1]} qpos, {eps[0].signals['qvel'].shape[1]} qvel, "
              f"{eps[0].signals['ctrl'].shape[1]} ctrl, ...)")
        cases = [
            ("s2r float32 lz4, whole episodes, no view", False, {"view_hz": 0}),
            ("s2r float32 lz4, whole episodes, view 50 Hz (default)", False, {}),
            ("s2r float32 lz4, per-step append, no view", True, {"view_hz": 0}),
            ("s2r float32 lz4, per-step append, view 50 Hz", True, {}),
            ("s2r float32 zstd, whole episodes, no view", False, {"view_hz": 0, "compression": "zstd"}),
            ("s2r float32 zstd, whole episodes, view 50 Hz", False, {"compression": "zstd"}),
            ("s2r float32 none, whole episodes, no view", False, {"view_hz": 0, "compression": "none"}),
            ("s2r float32 none, whole episodes, view 50 Hz", False, {"compression": "none"}),
            ("s2r float64 zstd, whole episodes, no view", False, {"view_hz": 0, "float_dtype": np.float64,
                                                                  "compression": "zstd"}),
            ("s2r float64 none, whole episodes, no view", False, {"view_hz": 0, "float_dtype": np.float64,
                                                                  "compression": "none"}),
        ]
        print(f"{'format':56s} {'write MB/s':>10s} {'steps/s':>10s} {'read MB/s':>10s} {'steps/s':>10s} {'file MB':>8s}")
        for name, per_step, options in cases:
            path = tmp / "s2r.mcap"
            w = timed(lambda: s2r_write(path, eps, per_step, **options), args.repeats)  # noqa: B023
            r = timed(lambda: read_log(path), args.repeats)  # noqa: B023
            print(f"{name:56s} {mb / w:10.0f} {steps / w:10.0f} {mb / r:10.0f} {steps / r:10.0f} "
                  f"{path.stat().st_size / 1e6:8.2f}")
        path = tmp / "json.mcap"
        w = timed(lambda: json_write(path, eps), 1)
        r = timed(lambda: json_read(path), 1)
        print(f"{'per-step JSON (mcap json channel, zstd)':56s} {mb / w:10.1f} {steps / w:10.0f} {mb / r:10.1f} "
              f"{steps / r:10.0f} {path.stat().st_size / 1e6:8.2f}")


if __name__ == "__main__":
    main()
