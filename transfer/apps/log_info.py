"""`s2r log info FILE`: what a rollout log holds, and what a damaged one still yields.

    s2r log info outputs/rollout/2025-01-01_12-00-00/rollouts.mcap
    s2r log info target.mcap --episodes        # one line per episode as well

Prints the robot, episode count and durations, targets and controllers, the signals
with their widths and dtypes, the rates, the Params recorded as truth, the Foxglove
channels (the plots and, if recorded, the 3D scene), the file size and chunk count, and — for a file cut off mid-write or with bad chunks — what was recovered
and what was lost. A file that is not MCAP, or an MCAP file of another program, is a
one-line error (exit 1).
"""

from __future__ import annotations

import argparse
import logging
from collections import Counter

import numpy as np

from robots.errors import UserError
from transfer.log_3d import SCENE_TOPIC, TF_TOPIC
from transfer.logs import LogContents, read_log


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="s2r log", description="inspect rollout logs (MCAP)")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="summarize a log: robot, episodes, signals, rates, recovery")
    info.add_argument("file")
    info.add_argument("--episodes", action="store_true", help="one line per episode")
    args = parser.parse_args(argv)
    logging.getLogger("transfer.logs").setLevel(logging.ERROR)  # the summary states any recovery
    contents = read_log(args.file)
    print(summary(contents, per_episode=args.episodes))
    if not contents.episodes:
        raise UserError(f"{args.file}: no episode could be read from it"
                        + ("" if contents.report.complete else " (the file was cut off before any data)"))


def summary(log: LogContents, per_episode: bool = False) -> str:
    """The text `s2r log info` prints."""
    r = log.report
    eps = log.episodes
    status = "complete" if not r.recovered else "RECOVERED"
    lines = [f"{r.path}: sim2real-transfer log, {r.file_bytes / 1e6:.2f} MB, {r.chunks_read} chunks, {status}"]
    if not eps:
        lines.append("episodes:  none recovered")
    else:
        durations = np.array([e.duration_s + e.meta.control_dt_s for e in eps])
        rates = sorted({f"{e.rate_hz:g} Hz" for e in eps})
        lines += [
            f"robot:     {', '.join(sorted({e.meta.robot for e in eps}))}",
            f"episodes:  {len(eps)}, {durations.sum():.1f} s in all ({_spread(durations)} s each), "
            f"{sum(e.steps for e in eps)} steps at {', '.join(rates)}",
            f"targets:   {_counts(e.meta.target or '-' for e in eps)}",
            f"control:   {_counts(e.meta.controller or '-' for e in eps)}",
            f"physics:   dt {', '.join(sorted({f'{e.meta.timestep_s * 1e3:g} ms' for e in eps}))}, control every "
            f"{', '.join(sorted({f'{e.meta.control_dt_s * 1e3:g} ms' for e in eps}))}, "
            f"source {', '.join(sorted({e.meta.source for e in eps}))}",
            "signals:   " + ", ".join(f"{k} {_shape(v)} {v.dtype}" for k, v in eps[0].signals.items()),
        ]
        params = sorted({a for e in eps for a in e.meta.params})
        lines.append(f"truth:     {', '.join(params) if params else 'no Params recorded'}")
        noise = {str(n) for i in log.info if any((n := i.recording.get("noise") or {}).values())}
        if noise:
            lines.append(f"noise:     {', '.join(sorted(noise))}")
    lines.append(f"foxglove:  {_foxglove(r.topics)}")
    if r.recovered or r.notes:
        lines.append(f"recovery:  read {r.bytes_read} of {r.file_bytes} bytes, {r.chunks_read} chunks, "
                     f"{len(r.bad_records)} bad record(s) skipped")
        lines += [f"  - {n}" for n in r.notes]
    if per_episode:
        for e, i in zip(eps, log.info):
            lines.append(f"  episode {i.index:4d} rows {i.first_row}-{i.first_row + e.steps - 1}  "
                         f"{e.duration_s + e.meta.control_dt_s:7.2f} s  {e.meta.target}  env {i.recording.get('env', '-')}")
    return "\n".join(lines)


def _foxglove(topics: tuple[str, ...]) -> str:
    plots = sum(t.endswith("/state") for t in topics)
    shown = [f"plots on {plots} /s2r/epNNNN/state channel(s)" if plots else "no plot channels"]
    if TF_TOPIC in topics:
        shown.append(f"3D scene on {SCENE_TOPIC} and {TF_TOPIC} (the models attached)")
    else:
        shown.append("no 3D scene")
    return ", ".join(shown)


def _spread(x: np.ndarray) -> str:
    return f"{x.min():.2f}" if np.ptp(x) < 1e-9 else f"{x.min():.2f}-{x.max():.2f}"


def _shape(v: np.ndarray) -> str:
    return "x".join(str(d) for d in v.shape[1:]) or "1"


def _counts(items) -> str:
    c = Counter(items)
    shown = ", ".join(f"{k} ({n})" for k, n in list(c.items())[:6])
    return shown + (f", ... {len(c) - 6} more" if len(c) > 6 else "")
