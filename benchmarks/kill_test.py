"""Kill training, rollout and a local sweep with SIGKILL at random points; check that nothing is lost or mixed.

    python benchmarks/kill_test.py --kills 20            # every kind, 20 kills each
    python benchmarks/kill_test.py --kinds train --kills 5 --seed 1

Per kind, `--kills` times: start the command in a fresh directory, SIGKILL it at a
uniformly random moment of its run, then check what it left:
- train: every `model_*.pt`, `best.pt` and `train_state.json` left behind loads (none
  corrupted); `resume=true` continues from the newest checkpoint's iteration and its
  history's iterations only increase (the run's own, never another's).
- rollout: the log is recovered by `transfer.logs.read_log`; every episode (they run in
  lockstep) lost at most one flush interval (`log.flush_every_s`, 1 s) against the
  longest recovered one.
- sweep: no job finishes after the kill and no worker outlives it by more than 2 s;
  re-running the sweep completes every job, each results.json in its own job's directory
  (its config's seed is the one in the directory's name).
Prints one line per kill and a summary; exits 1 if any check failed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TRAIN = ["num_envs=16", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.5", "nthread=1",
         "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]",
         "policy.save_interval=1", "eval_every=2"]


def s2r(args: list[str], cwd: Path, wait: bool = True):
    cmd = [sys.executable, "-m", "transfer.cli", *args]
    if wait:
        return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
    return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def kill_at(proc: subprocess.Popen, delay_s: float) -> float:
    """SIGKILL proc (only it, not its children) after delay_s; the kill's wall time."""
    time.sleep(delay_s)
    t = time.time()
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    return t


def train_case(work: Path, rng: np.random.Generator) -> tuple[bool, str]:
    from policies.checkpoints import TrainState, read_checkpoint

    run = work / "run"
    proc = s2r(["train", *TRAIN, "max_iterations=400", f"run_dir={run}"], work, wait=False)
    kill_at(proc, float(rng.uniform(3.0, 12.0)))
    bad = []
    ckpts = sorted(run.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    for p in [*ckpts, run / "best.pt"]:
        if p.exists():
            try:
                read_checkpoint(p)
            except Exception as e:  # noqa: BLE001 - any failure to load is the corruption we count
                bad.append(f"{p.name}: {e}")
    bad += [f"{p.name} incomplete" for p in ckpts if not zipfile.is_zipfile(p)]
    try:
        TrainState.load(run)
    except Exception as e:  # noqa: BLE001
        bad.append(f"train_state.json: {e}")
    if not ckpts:
        return not bad, f"killed before the first checkpoint; {'; '.join(bad) or 'nothing corrupted'}"
    last = int(ckpts[-1].stem.split("_")[1])
    res = s2r(["train", *TRAIN, "resume=true", "max_iterations=2", f"run_dir={run}"], work)
    if res.returncode != 0:
        return False, f"resume failed: {res.stderr.strip().splitlines()[-1:]}"
    out = json.loads((run / "results.json").read_text())
    iters = [r["iteration"] for r in out["history"]]
    ok = not bad and out["iterations"] == last + 3 and iters == sorted(set(iters))
    return ok, (f"{len(ckpts)} checkpoints, newest model_{last}.pt; resumed to iteration {out['iterations']} "
                f"(want {last + 3}); history {iters[:3]}..{iters[-2:]}; corrupted: {bad or 0}")


def rollout_case(work: Path, rng: np.random.Generator) -> tuple[bool, str]:
    from transfer.logs import read_log

    log = work / "r.mcap"
    proc = s2r(["rollout", "episodes=4", "duration_s=30", "nthread=1", f"out={log}"], work, wait=False)
    kill_at(proc, float(rng.uniform(2.0, 8.0)))
    if not log.exists():
        return True, "killed before the log was opened: nothing to lose"
    try:
        contents = read_log(log)
    except Exception as e:  # noqa: BLE001
        return False, f"unrecoverable log: {e}"
    if not contents.episodes:
        return True, f"no episode data yet ({log.stat().st_size} bytes)"
    durations = np.array([e.duration_s + e.meta.control_dt_s for e in contents.episodes])
    ended = np.array([i.rows_written is not None for i in contents.info])
    # members are recorded one after another, their episodes in lockstep: the ended ones must be
    # whole, and the open ones (of the member in progress) lose at most the unflushed block
    whole = bool(np.all(durations[ended] >= 30.0 - 1e-6)) if ended.any() else True
    open_ = durations[~ended]
    lost = float(open_.max() - open_.min()) if open_.size else 0.0
    blocks = bool(np.allclose(open_, np.round(open_))) if open_.size else True  # whole 1 s blocks only
    return whole and blocks and lost <= 1.0 + 1e-9, (
        f"{int(ended.sum())} ended episodes {'whole' if whole else 'CUT'}, {open_.size} open ones at "
        f"{open_.min() if open_.size else 0:.2f}-{open_.max() if open_.size else 0:.2f} s in whole 1 s blocks: "
        f"{'yes' if blocks else 'no'} (lost: the unflushed block, < 1 s)")


def sweep_case(work: Path, rng: np.random.Generator) -> tuple[bool, str]:
    sweep = work / "sweep"
    args = ["run", "-m", "hydra/launcher=local", "robot=hopper", "controller=hop", "duration_s=20", "video=false",
            "nthread=1", "seed=0,1,2,3", f"hydra.sweep.dir={sweep}"]
    proc = s2r(args, work, wait=False)
    end, workers = time.time() + float(rng.uniform(1.0, 10.0)), set()
    while time.time() < end:  # the workers, seen while they are still the sweep's children
        workers |= set(_loky_children(proc.pid))
        time.sleep(0.1)
    t_kill = kill_at(proc, 0.0)
    time.sleep(2.0)
    alive = [p for p in workers if _busy(p)]
    idle = [p for p in workers if p not in alive and os.path.exists(f"/proc/{p}")]
    for p in workers:  # idle orphans wait for loky's idle timeout: end them here
        with contextlib.suppress(ProcessLookupError):
            os.kill(p, signal.SIGKILL)
    late = [str(p.parent.name) for p in sweep.glob("*/results.json") if p.stat().st_mtime > t_kill + 0.5]
    res = s2r(args, work)
    done = sorted(sweep.glob("*/results.json"))
    mixed = []
    for p in done:
        cfg = (p.parent / "config.yaml").read_text()
        seed = re.search(r"seed=(\d+)", p.parent.name).group(1)  # type: ignore[union-attr]
        if f"seed: {seed}\n" not in cfg:
            mixed.append(p.parent.name)
    ok = res.returncode == 0 and not late and not mixed and len(done) == 4
    return ok and not alive, (f"jobs finished after the kill: {late or 0}; workers busy 2 s after: {alive or 0} "
                              f"(idle, never given a job: {len(idle)}); re-run completed {len(done)}/4, "
                              f"mixed: {mixed or 0}")


def _loky_children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(line.split()[0]) for line in out.splitlines() if "LokyProcess" in line]


def _busy(pid: int) -> bool:
    """Alive and using the CPU (an orphaned idle loky worker waits for its idle timeout, running nothing)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            a = f.read().split()
        time.sleep(0.5)
        with open(f"/proc/{pid}/stat") as f:
            b = f.read().split()
    except FileNotFoundError:
        return False
    return b[2] != "Z" and int(b[13]) + int(b[14]) > int(a[13]) + int(a[14])


CASES = {"train": train_case, "rollout": rollout_case, "sweep": sweep_case}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=20)
    parser.add_argument("--kinds", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    logging.getLogger("transfer.logs").setLevel(logging.ERROR)  # each recovery is summarized in the kill's line
    failures: dict[str, int] = {}
    for kind in args.kinds:
        failures[kind] = 0
        for k in range(args.kills):
            with tempfile.TemporaryDirectory(prefix=f"kill_{kind}_") as d:
                ok, what = CASES[kind](Path(d), rng)
            failures[kind] += not ok
            print(f"{kind:8s} kill {k + 1:2d}/{args.kills}: {'ok  ' if ok else 'FAIL'} {what}", flush=True)
    print("summary: " + ", ".join(f"{k}: {args.kills - n}/{args.kills} ok" for k, n in failures.items()))
    sys.exit(1 if any(failures.values()) else 0)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main()
