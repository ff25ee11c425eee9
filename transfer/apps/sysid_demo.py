"""The sysid loop of `make demo`: record the held-out robot, identify it, a DR around it.

    from transfer.apps.sysid_demo import sysid_demo       # inside a Hydra app, or hydra.initialize_config_dir("configs")
    result = sysid_demo(out_dir, robot="littledog", target="littledog_b")
    result["identified"]      # identified.yaml, for dr=from_sysid sysid_result=...
    print(summary(result))    # one line per Param for the demo's output

The held-out target plays the real robot. Its robot (the first member's Params and
actuators, on the flat floor: `floor=flat`, the world sysid replays in) is recorded under the standing
multisine excitation for `episodes` x `duration_s` seconds with sensor noise, exactly as
`s2r rollout` does (0.05 rad: at 0.1 rad the feet slip on littledog_b's 0.7 friction,
which no window replay follows), and `s2r sysid` (trajectory matching on `max_windows` windows of
0.5 s, fewer than its default 48, for time: `sysid_windows` of demo.yaml) fits `params` to that log. The
demo then trains a policy under `dr=from_sysid` around the estimate and evaluates it on
the held-out table beside the others. The command line equivalent:

    s2r rollout robot=littledog controller=excite target=littledog_b \\
        member=rocks_6.4 floor=flat episodes=3 duration_s=20 noise.qpos_std=0.001 noise.qvel_std=0.02 out=target.mcap
    s2r sysid robot=littledog logs=[target.mcap] params=[...] max_windows=32
    s2r train robot=littledog dr=from_sysid sysid_result=outputs/sysid/<run>/identified.yaml
"""

from __future__ import annotations

import inspect
import json
import time
from collections.abc import Sequence
from pathlib import Path

from omegaconf import open_dict

PARAMS = (
    "joint/.*/damping", "joint/.*/frictionloss", "joint/.*/armature", "actuator/.*/kp",
    "actuator/.*/delay", "body/trunk/mass", "geom/.*/friction",
)
"""What the demo identifies: the issue's list, with the friction of every geom (the
held-out targets set the ground's and the feet's together)."""


def sysid_demo(out: Path, robot: str, target: str, params: Sequence[str] = PARAMS, episodes: int = 3,
               duration_s: float = 20.0, amplitude_rad: float = 0.05, noise=(0.001, 0.02),
               max_windows: int = 32, nthread: int | None = None) -> dict:
    """Record, identify; the sysid results plus `log`, `identified` and `seconds`."""
    from transfer.apps.common import compose
    from transfer.apps.rollout import main as rollout_app
    from transfer.apps.sysid_app import main as sysid_app
    from transfer.targets import Target

    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "target.mcap"
    target_cfg = compose("rollout", overrides=[f"robot={robot}", f"target={target}"]).target
    member = next(iter(Target.from_config(target_cfg).members)).name
    rec = compose("rollout", overrides=[
        f"robot={robot}", "controller=excite", f"controller.amplitude_rad={amplitude_rad}", f"target={target}",
        f"member={member}", "floor=flat", f"episodes={episodes}", f"duration_s={duration_s}", f"noise.qpos_std={noise[0]}",
        f"noise.qvel_std={noise[1]}", f"out={log_path}"])
    _with_nthread(rec, nthread)
    recorded = inspect.unwrap(rollout_app)(rec, out)  # the app's fn(cfg, out), not its Hydra main
    fit_dir = out / "sysid"
    fit_dir.mkdir(exist_ok=True)
    sid = compose("sysid", overrides=[
        f"robot={robot}", f"logs=[{log_path}]", f"params=[{','.join(params)}]", "report=false",
        f"max_windows={max_windows}"])
    _with_nthread(sid, nthread)
    results = inspect.unwrap(sysid_app)(sid, fit_dir)
    (fit_dir / "results.json").write_text(json.dumps(results, indent=2, default=float))
    return {**results, "log": str(log_path), "member": member, "recorded_s": recorded["episodes"] * duration_s,
            "identified": str(fit_dir / "identified.yaml"), "seconds": time.perf_counter() - t0}


def _with_nthread(cfg, nthread: int | None) -> None:
    with open_dict(cfg):
        cfg.nthread = nthread


def summary(result: dict) -> str:
    """Per Param: estimate, truth, error, identified; one line each."""
    lines = [f"identified from {result['recorded_s']:g} s of {result['member']} logs in {result['runtime_s']:.0f} s:"]
    for address, p in result["params"].items():
        truth = "" if p.get("truth") is None else f"truth {p['truth']:.4g}"
        if p["identifiable"]:
            err = "" if p.get("error_pct") is None else f" ({p['error_pct']:.1f} %)"
            lines.append(f"  {address:24s} {p['estimate']:.4g} [{p['ci'][0]:.4g}, {p['ci'][1]:.4g}] {truth}{err}")
        else:
            lines.append(f"  {address:24s} not identified ({p.get('note', '')}) {truth}")
    return "\n".join(lines)
