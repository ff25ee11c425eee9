"""Score simulators against held-out target logs: one step and open loop, split every way.

    methods = {"nominal": Method(setup), "residual": Method(setup, hook)}
    report = compare(methods, episodes, layout, horizon_s=1.0, stride_s=0.25)
    report["nominal"]["one_step"]["joint_vel_rad_s"], report["residual"]["open_loop"]["joint_pos_rad_end"]

Every method replays the same transitions and windows (`transfer.residual.replay`), plus
the `persistence` baseline (the next state is the current one). All errors are mean
absolute errors in the state's units:

- `one_step`: from each logged state under its logged command, one control step:
  joint velocities [rad/s] (the headline) and positions [rad], base linear [m/s] and
  angular [rad/s] velocity; per joint; per body (world position of every link [m]);
  and per foot by contact mode: `stance` (in contact at t and t+1), `flight` (at
  neither), `touchdown` / `liftoff` (within the window of a switch), each the joint
  velocity error of that foot's leg (the joints between it and the base), with counts.
- `open_loop`: windows of `horizon_s` fed the logged commands: joint position [rad] and
  base position [m] error against horizon (`curve_*`, at `horizon_s` ticks), and at the
  window's end (`*_end`) per joint and per body. Diverged windows are left out
  (`diverged` counts them).
- `gate` (residual methods): mean gate and the fraction gated to exactly 0 on these
  transitions: how much of the held-out data the residual considered in support.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from transfer.residual.data import ReplaySetup, Transitions
from transfer.residual.features import JointLayout
from transfer.residual.hook import ResidualHook
from transfer.residual.replay import OpenLoop, one_step, open_loop
from transfer.rollouts import Episode

log = logging.getLogger(__name__)
MODES = ("stance", "flight", "touchdown", "liftoff")


@dataclass(frozen=True)
class Method:
    """A simulator to score: a replay setup (robot, board, Params) and an optional residual hook."""

    setup: ReplaySetup
    hook: ResidualHook | None = None


def body_positions(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """World positions (n, nbody − 1, 3) of every body but the world, by forward kinematics."""
    data = mujoco.MjData(model)
    out = np.empty((len(qpos), model.nbody - 1, 3))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[i] = data.xpos[1:]
    return out


def leg_joints(model: mujoco.MjModel, layout: JointLayout, foot_geom: str) -> np.ndarray:
    """Indices into layout of the joints on the bodies from the foot's body up to the base."""
    bodies = set()
    b = int(model.geom_bodyid[model.geom(foot_geom).id])
    while b > 0:
        bodies.add(b)
        b = int(model.body_parentid[b])
    return np.array([k for k, n in enumerate(layout.names) if int(model.jnt_bodyid[model.joint(n).id]) in bodies],
                    dtype=int)


def _mean(x: np.ndarray, mask: np.ndarray | None = None) -> float | None:
    x = x if mask is None else x[mask]
    return float(x.mean()) if x.size else None


def one_step_report(model: mujoco.MjModel, layout: JointLayout, tr: Transitions, qpos: np.ndarray,
                    qvel: np.ndarray, feet: Sequence[str], true_bodies: np.ndarray) -> dict:
    """The one-step errors of predicted (qpos, qvel) against tr's next states."""
    dv = np.abs(qvel - tr.next_qvel)
    dq = np.abs(qpos - tr.next_qpos)
    jv = dv[:, layout.dof]
    out: dict = {"joint_vel_rad_s": _mean(jv), "joint_pos_rad": _mean(dq[:, layout.qpos]),
                 "per_joint_vel_rad_s": dict(zip(layout.names, jv.mean(0).tolist()))}
    if layout.base_dof is not None:
        d = layout.base_dof
        out["base_lin_vel_m_s"] = _mean(dv[:, d : d + 3])
        out["base_ang_vel_rad_s"] = _mean(dv[:, d + 3 : d + 6])
    err_b = np.linalg.norm(body_positions(model, qpos) - true_bodies, axis=-1).mean(0)
    out["per_body_pos_m"] = {model.body(b + 1).name: float(e) for b, e in enumerate(err_b)}
    if tr.contacts is not None and tr.next_contacts is not None and tr.touchdown is not None and tr.liftoff is not None:
        contact: dict = {}
        for f, foot in enumerate(feet):
            leg = leg_joints(model, layout, foot)
            err = jv[:, leg].mean(1) if len(leg) else jv.mean(1)
            c0, c1 = tr.contacts[:, f], tr.next_contacts[:, f]
            masks = {"stance": c0 & c1, "flight": ~c0 & ~c1, "touchdown": tr.touchdown[:, f], "liftoff": tr.liftoff[:, f]}
            contact[foot] = {m: {"joint_vel_rad_s": _mean(err, k), "transitions": int(k.sum())} for m, k in masks.items()}
        out["contact"] = contact
    return out


def open_loop_report(model: mujoco.MjModel, layout: JointLayout, ol: OpenLoop, dt: float) -> dict:
    ok = ~ol.diverged
    q_err = np.abs(ol.pred_qpos[ok][..., layout.qpos] - ol.true_qpos[ok][..., layout.qpos])  # (W, H+1, J)
    out: dict = {"windows": int(len(ol.start)), "diverged": int(ol.diverged.sum()),
                 "horizon_s": (np.arange(1, q_err.shape[1]) * dt).tolist(),
                 "curve_joint_pos_rad": q_err[:, 1:].mean(axis=(0, 2)).tolist() if ok.any() else []}
    if not ok.any():
        return out
    out["joint_pos_rad_end"] = float(q_err[:, -1].mean())
    out["per_joint_pos_rad_end"] = dict(zip(layout.names, q_err[:, -1].mean(0).tolist()))
    if layout.base_qpos is not None:
        a = layout.base_qpos
        b_err = np.linalg.norm(ol.pred_qpos[ok][..., a : a + 3] - ol.true_qpos[ok][..., a : a + 3], axis=-1)
        out["curve_base_pos_m"] = b_err[:, 1:].mean(0).tolist()
        out["base_pos_m_end"] = float(b_err[:, -1].mean())
    err_b = np.linalg.norm(body_positions(model, ol.pred_qpos[ok][:, -1]) - body_positions(model, ol.true_qpos[ok][:, -1]),
                           axis=-1).mean(0)
    out["per_body_pos_m_end"] = {model.body(b + 1).name: float(e) for b, e in enumerate(err_b)}
    return out


def compare(methods: Mapping[str, Method], episodes: Sequence[Episode], layout: JointLayout,
            horizon_s: float = 1.0, stride_s: float = 0.25, contact_window: int = 2) -> dict:
    """{method: {one_step, open_loop}} for every method and the persistence baseline."""
    first = next(iter(methods.values())).setup
    model = first.sim(1).model
    dt = first.graph.meta.control_dt_s
    horizon, stride = int(round(horizon_s / dt)), max(1, int(round(stride_s / dt)))
    tr = Transitions.from_episodes(episodes, contact_window)
    feet = episodes[0].meta.feet or first.graph.meta.feet
    true_bodies = body_positions(model, tr.next_qpos)
    report = {"persistence": {
        "one_step": one_step_report(model, layout, tr, tr.qpos, tr.qvel, feet, true_bodies),
        "open_loop": open_loop_report(model, layout, open_loop(first, episodes, horizon, stride, persistence=True), dt)}}
    for name, m in methods.items():
        q1, v1 = one_step(m.setup, tr, m.hook)
        entry = {"one_step": one_step_report(model, layout, tr, q1, v1, feet, true_bodies)}
        if m.hook is not None:
            bound = m.hook.layout if m.hook.layout is not None else m.hook.bind(m.setup.sim(1))
            gate = m.hook.model.predict(bound, tr.qpos, tr.qvel, tr.ctrl, tr.prev_ctrl)["gate"]
            entry["gate"] = {"mean": float(gate.mean()), "zero_fraction": float((gate == 0).mean())}
        entry["open_loop"] = open_loop_report(model, layout, open_loop(m.setup, episodes, horizon, stride, m.hook), dt)
        report[name] = entry
        log.info("%s: one-step %.4g rad/s, open loop at %.2g s %.4g rad", name, entry["one_step"]["joint_vel_rad_s"],
                 horizon_s, entry["open_loop"].get("joint_pos_rad_end", float("nan")))
    return report
