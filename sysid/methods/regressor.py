"""Inertial identification: Pinocchio's joint-torque regressor on logs of the hung robot.

    est = fit_regressor(problem, rng)          # problem.fixed_base, logs with actuator_force
    est.params["joint/.*/armature"].value, .ci, .identifiable
    est.report["regressor"]["base_parameters"], ["consistency"]

The rigid-body dynamics are linear in the inertial parameters: with each moving body's
10 (m, m c, I about its joint frame; `pinocchio.Inertia.toDynamicParameters`) and each
driven joint's armature, damping and dry friction,

    tau = Y(q, v, a) pi + armature a + damping v + frictionloss sign(v),

where Y is `pinocchio.computeJointTorqueRegressor` on the Pinocchio twin of the model
(`robots.pinocchio_bridge`) and tau the logged actuator torques (through the gears).
Only logs of the robot hung from its base qualify: on the ground, unknown contact forces
enter every row. q, v and tau are smoothed alike (Savitzky-Golay); a is the forward
difference of v for a log at the physics rate (exactly mj_step's v[t+1] = v[t] + dt a[t]),
else the filter's derivative; a set-point step between rows puts a torque jump inside
that derivative, so log at the physics rate with smooth set-points. Rows where a joint
barely moves (|v| < v_min) are left out of that joint's equation: there dry friction is
anything up to its limit, not the sign law.

Logs from the simulator (`meta.source == "sim"`) get its integrator's terms: Euler and
the implicit integrators apply joint damping to v[t+1] = v + dt a, and the implicit ones
the servo's kd too, which would otherwise show up as armature + dt (damping + kd).

Base parameters: the columns of W (one block of rows per sample), scaled to unit norm,
are ranked by QR with column pivoting; the first r (r = numerical rank) are the
independent ones and every other column is a combination of them, so the identifiable
quantities are the r base parameters beta = pi_B + K pi_D (K = R11^-1 R12), estimated by
least squares with covariance sigma^2 (W_B^T W_B)^-1. A named Param (one column, or the
sum of its elements' columns when shared) is identifiable only if its unit vector lies
in the row space of W (it is a combination of base parameters) and its interval is narrow;
a body's mass on a revolute chain, say, usually is not.

Physical consistency: the full parameter vector is completed from the nominal model by
the change that fits the data, smallest relative to each nominal value, and each body's
pseudo-inertia
J = [[Sigma, h], [h^T, m]] (Sigma = tr(I)/2 - I, about the joint frame) must be positive
definite (positive mass, the inertia triangle inequalities and more; Wensing et al.
2017), armature, damping and dry friction >= 0. The report lists every violation; a
consistent completion may still exist where the minimum-change one is not (that is an
LMI feasibility problem, not solved here).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal
import scipy.special

from robots.errors import UserError
from robots.pinocchio_bridge import PinocchioRobot, to_pinocchio
from sysid.backend import pinocchio
from sysid.estimate import Estimate, ParamEstimate
from sysid.identifiability import WEAK
from sysid.params import FitParam
from sysid.problem import SysidProblem

log = logging.getLogger(__name__)
DYN = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's dynamic parameters of a body, in order."""
JOINT = ("armature", "damping", "frictionloss")
SUPPORTED = {"body": ("mass",), "joint": JOINT}


@dataclass(frozen=True)
class Columns:
    """The unknowns: names, nominal values, and which ones named Params share."""

    names: list[str]
    nominal: np.ndarray
    groups: dict[str, list[int]]
    """Address -> indices of the element columns it merges into one unknown."""
    weights: dict[str, np.ndarray]
    """Address -> each element's weight in the merged column (1, or its nominal for a factor)."""


def fit_regressor(problem: SysidProblem, rng: np.random.Generator, v_min: float = 0.05,
                  window: int = 7, max_samples: int = 4000, rel_ci: float = 0.05) -> Estimate:
    """Sysid method: base parameters and named inertial/friction Params by regression.

    Args:
        problem: a problem of logs of the robot hung from its base, with actuator_force.
        rng: picks the samples when the logs have more than max_samples rows.
        v_min: joint speed [rad/s] below which a row is left out of that joint's equation.
        window: Savitzky-Golay window [rows] for smoothing (< 5: none).
        rel_ci: identifiable if the 95 % half-width is below this fraction of the value.

    Raises:
        UserError: floating-base logs, no actuator_force, or a Param it cannot fit.
    """
    t0 = time.perf_counter()
    _check(problem)
    pin = pinocchio()
    robot = to_pinocchio(problem.spec)
    cols = _columns(problem, robot)
    W, tau = _rows(problem, robot, cols, pin, rng, v_min, window, max_samples)
    # merge the columns a shared Param names into one unknown
    A, names, nominal, merged = _merged(W, cols)
    scale = np.linalg.norm(A, axis=0)
    live = scale > 0
    As = A[:, live] / scale[live]
    _, R, piv = scipy.linalg.qr(As, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > WEAK * 1e-3 * diag[0]))
    base, rest = piv[:rank], piv[rank:]
    coef, *_ = np.linalg.lstsq(As[:, base], tau, rcond=None)
    resid = tau - As[:, base] @ coef
    dof = max(len(tau) - rank, 1)
    sigma2 = float(resid @ resid / dof)
    t95 = float(scipy.special.stdtrit(dof, 0.975))
    cov_base = sigma2 * np.linalg.inv(As[:, base].T @ As[:, base])
    K = np.linalg.solve(R[:rank, :rank], R[:rank, rank:]) if len(rest) else np.zeros((rank, 0))
    live_names = [n for n, ok in zip(names, live) if ok]
    live_scale = scale[live]
    report = {
        "warning": _rate_warning(problem),
        "samples": int(len(tau) // max(1, problem.model.nv)), "rows": int(len(tau)), "unknowns": len(names),
        "rank": rank, "residual_rms_nm": float(np.sqrt(sigma2)),
        "base_parameters": _base_report(base, rest, K, coef, cov_base, live_names, live_scale, t95),
    }
    full = _completion(As, tau, nominal[live] * live_scale, rank)
    values = nominal.copy()
    values[live] = full / live_scale
    report["consistency"] = _consistency(_expanded(values, names, cols), cols.names, robot, pin)
    params = {}
    null = _null_space(As, rank)
    normal_inv = np.linalg.pinv(As.T @ As)
    for fp in problem.params:
        k = merged[fp.address]
        params[fp.address] = _named(fp, k, live, live_scale, normal_inv, null, values, sigma2, t95, rel_ci, problem)
    report["runtime_s"] = time.perf_counter() - t0
    return Estimate(problem.graph.name, params, {"method": "regressor", "regressor": report,
                                                 "runtime_s": report["runtime_s"]})


def _rate_warning(problem: SysidProblem) -> str:
    """Why the accelerations may be poor: rows that span several physics steps."""
    if problem.substeps == 1:
        return ""
    msg = (f"rows every {problem.substeps} physics steps: the differentiated accelerations span "
           "set-point steps, so inertial estimates are rough; log at the physics rate for this method")
    log.warning("regressor: %s", msg)
    return msg


def _check(problem: SysidProblem) -> None:
    if not problem.fixed_base:
        raise UserError(
            "method=regressor needs logs of the robot hung from its base (no free joint in the log): "
            "on the ground, unknown contact forces enter every joint's torque balance; use method=trajectory"
        )
    for i, ep in enumerate(problem.episodes):
        if "actuator_force" not in ep.signals:
            raise UserError(f"logs[{i}] has no 'actuator_force' signal; method=regressor needs the applied torques")
    for fp in problem.params:
        if fp.param.attr not in SUPPORTED.get(fp.param.kind, ()):
            raise UserError(
                f"Param {fp.address!r}: the regressor fits body masses and joint armature, damping and "
                "frictionloss; use method=trajectory for it"
            )


def _columns(problem: SysidProblem, robot: PinocchioRobot) -> Columns:
    model, pm = problem.model, robot.model
    names: list[str] = []
    nominal: list[float] = []
    for j in range(1, pm.njoints):
        body = _body_of(model, pm.names[j])
        names += [f"{body}.{p}" for p in DYN]
        nominal += list(pm.inertias[j].toDynamicParameters())
    for i in range(pm.nv):
        dof = robot.v_index[i]
        joint = model.joint(model.dof_jntid[dof]).name
        names += [f"{joint}.{p}" for p in JOINT]
        nominal += [model.dof_armature[dof], model.dof_damping[dof], model.dof_frictionloss[dof]]
    groups: dict[str, list[int]] = {}
    weights: dict[str, np.ndarray] = {}
    for fp in problem.params:
        key = "m" if fp.param.kind == "body" else fp.param.attr
        groups[fp.address] = [names.index(f"{e}.{key}") for e in fp.param.names]
        weights[fp.address] = np.ones(len(fp.param.names)) if fp.shared == "value" else fp.nominal[:, 0]
    return Columns(names, np.asarray(nominal, float), groups, weights)


def _body_of(model, joint_name: str) -> str:
    return model.body(model.jnt_bodyid[model.joint(joint_name).id]).name


def _rows(problem, robot, cols, pin, rng, v_min, window, max_samples):
    """W (rows, unknowns) and tau (rows,), stacked over samples (Pinocchio dof order)."""
    model, pm = problem.model, robot.model
    pdata = pm.createData()
    nv = pm.nv
    damp_implicit, kv = _implicit_terms(model)
    W_all, tau_all = [], []
    for ep in problem.episodes:
        dt = ep.meta.control_dt_s
        w = min(window, (len(ep.signals["time"]) - 1) // 2 * 2 + 1)
        smooth = {k: _smoothed(ep.signals[k], w) for k in ("qpos", "qvel", "actuator_force")}
        if problem.substeps == 1:
            # a log at the physics rate: mj_step's own v[t+1] = v[t] + dt a[t]
            acc = np.vstack([np.diff(smooth["qvel"], axis=0) / dt, np.zeros((1, model.nv))])
            last = len(acc) - 1
        else:
            acc = scipy.signal.savgol_filter(ep.signals["qvel"], max(w, 5), 3, deriv=1, delta=dt, axis=0)
            last = len(acc)
        sim = ep.meta.source == "sim"
        qfrc = np.zeros((len(acc), model.nv))
        for i in range(model.nu):
            qfrc[:, model.jnt_dofadr[model.actuator_trnid[i, 0]]] += model.actuator_gear[i, 0] * smooth["actuator_force"][:, i]
        if sim:  # the simulator integrates the servo's kd implicitly: it acts on v + dt a
            qfrc -= dt / problem.substeps * kv * acc
        rows = np.arange(w // 2, last - w // 2)
        if len(rows) > max_samples:
            rows = np.sort(rng.choice(rows, max_samples, replace=False))
        h = dt / problem.substeps
        for t in rows:
            q = robot.q_from_mujoco(smooth["qpos"][t])
            v = robot.v_from_mujoco(smooth["qpos"][t], smooth["qvel"][t])
            a = robot.a_from_mujoco(smooth["qpos"][t], smooth["qvel"][t], acc[t])
            Y = pin.computeJointTorqueRegressor(pm, pdata, q, v, a)
            idx = np.arange(nv)
            J = np.zeros((nv, 3 * nv))
            J[idx, 3 * idx] = a
            # implicit damping (sim logs): the damping force is -d v[t+1]
            J[idx, 3 * idx + 1] = v + (h * a * damp_implicit[robot.v_index] if sim else 0.0)
            J[idx, 3 * idx + 2] = np.sign(v)
            keep = np.abs(v) >= v_min
            W_all.append(np.hstack([Y, J])[keep])
            tau_all.append(qfrc[t][robot.v_index][keep])
    if not W_all:
        raise UserError("no usable rows for the regressor: the joints never move faster than v_min")
    return np.vstack(W_all), np.concatenate(tau_all)


def _smoothed(x: np.ndarray, window: int) -> np.ndarray:
    return scipy.signal.savgol_filter(x, window, 3, axis=0) if window >= 5 else np.asarray(x, float)


def _implicit_terms(model) -> tuple[np.ndarray, np.ndarray]:
    """Per MuJoCo dof: 1 where joint damping is integrated implicitly, and the servo kd
    the integrator treats implicitly (Euler: damping only; implicit(fast): both)."""
    import mujoco

    integ = model.opt.integrator
    implicit = integ in (mujoco.mjtIntegrator.mjINT_IMPLICIT, mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    damp = np.ones(model.nv) if integ != mujoco.mjtIntegrator.mjINT_RK4 else np.zeros(model.nv)
    kv = np.zeros(model.nv)
    if implicit:
        for i in range(model.nu):
            if model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE:
                g = model.actuator_gear[i, 0]
                kv[model.jnt_dofadr[model.actuator_trnid[i, 0]]] += -model.actuator_biasprm[i, 2] * g * g
    return damp, kv


def _merged(W: np.ndarray, cols: Columns):
    """Columns of shared Params summed into one unknown; the rest kept."""
    grouped = {i for idx in cols.groups.values() for i in idx}
    keep = [i for i in range(W.shape[1]) if i not in grouped]
    blocks = [W[:, keep]]
    names = [cols.names[i] for i in keep]
    nominal = list(cols.nominal[keep])
    merged = {}
    for address, idx in cols.groups.items():
        blocks.append(W[:, idx] @ cols.weights[address][:, None])
        merged[address] = len(names)
        names.append(address)
        nominal.append(float(cols.nominal[idx[0]] / cols.weights[address][0]))
    return np.hstack(blocks), names, np.asarray(nominal), merged


def _expanded(values: np.ndarray, names: list[str], cols: Columns) -> np.ndarray:
    """Merged unknowns back to one value per element column (cols.names order)."""
    out = cols.nominal.copy()
    index = {n: i for i, n in enumerate(names)}
    for i, n in enumerate(cols.names):
        if n in index:
            out[i] = values[index[n]]
    for address, idx in cols.groups.items():
        out[idx] = values[index[address]] * cols.weights[address]
    return out


def _null_space(As: np.ndarray, rank: int) -> np.ndarray:
    _, _, vt = np.linalg.svd(As, full_matrices=False)
    return vt[rank:].T


def _completion(As: np.ndarray, tau: np.ndarray, nominal_scaled: np.ndarray, rank: int) -> np.ndarray:
    """Scaled parameters: nominal plus the change that fits, smallest relative to each nominal.

    theta = nominal + D z with D = |nominal| (floored), z the minimum-norm solution: a
    relative change spreads over the parameters in proportion to their size, so a tiny
    product of inertia is not asked to absorb what a link mass should.
    """
    d = np.maximum(np.abs(nominal_scaled), 1e-3 * np.abs(nominal_scaled).max() + 1e-300)
    u, s, vt = np.linalg.svd(As * d, full_matrices=False)
    r = tau - As @ nominal_scaled
    z = vt[:rank].T @ ((u[:, :rank].T @ r) / s[:rank])
    return nominal_scaled + d * z


def _named(fp: FitParam, k: int, live, scale, normal_inv, null, values, sigma2, t95, rel_ci, problem) -> ParamEstimate:
    common = dict(address=fp.address, shared=fp.shared, nominal=fp.nominal_value, prior=(fp.lower, fp.upper),
                  elements=fp.param.names, method="regressor", truth=problem.truth(fp.address))
    if not live[k]:
        return ParamEstimate(value=float(values[k]), ci=(fp.lower, fp.upper), identifiable=False,
                             note="no logged torque depends on it", **common)
    j = int(np.sum(live[:k]))
    e = np.zeros(normal_inv.shape[0])
    e[j] = 1.0
    leak = float(np.linalg.norm(null.T @ e)) if null.size else 0.0
    value = float(values[k])
    if leak > 1e-6:
        return ParamEstimate(value=value, ci=(fp.lower, fp.upper), identifiable=False,
                             note="not a combination of base parameters: the data cannot separate it", **common)
    # estimable: its variance through the pseudo-inverse of the scaled normal matrix
    var = sigma2 * float(e @ normal_inv @ e)
    half = t95 * np.sqrt(var) / scale[j]
    ok = half <= rel_ci * max(abs(value), 0.1 * fp.scale)
    note = "" if ok else f"95% interval ±{100 * half / max(abs(value), 1e-300):.3g}% of its value"
    return ParamEstimate(value=value, ci=(value - half, value + half), identifiable=bool(ok), note=note, **common)


def _base_report(base, rest, K, coef, cov, names, scale, t95) -> list[dict]:
    """Each base parameter as 'name + k1 other1 + ...' with its estimate and interval."""
    out = []
    for i, b in enumerate(base):
        terms = [(names[b], 1.0)]
        # beta_i (scaled) = s_b pi_b + sum_j K_ij s_j pi_j  ->  in units of pi_b
        for j, d in enumerate(rest):
            c = K[i, j] * scale[d] / scale[b]
            if abs(c) > 1e-9:
                terms.append((names[d], float(c)))
        terms.sort(key=lambda t: -abs(t[1]))
        value = float(coef[i] / scale[b])
        half = float(t95 * np.sqrt(cov[i, i]) / scale[b])
        shown = " + ".join(f"{c:.4g} {n}" if c != 1.0 else n for n, c in terms[:4])
        out.append({"expression": shown + (f" + {len(terms) - 4} more" if len(terms) > 4 else ""),
                    "estimate": value, "ci": [value - half, value + half]})
    return out


def _consistency(values: np.ndarray, names: list[str], robot: PinocchioRobot, pin) -> dict:
    """Per body: pseudo-inertia positive definite; per joint: friction terms >= 0."""
    out: dict = {"bodies": {}, "joints": {}, "consistent": True}
    index = {n: i for i, n in enumerate(names)}
    bodies = sorted({n.rpartition(".")[0] for n in names if n.endswith(".m")})
    for body in bodies:
        pi = np.array([values[index[f"{body}.{p}"]] for p in DYN])
        eig = float(np.linalg.eigvalsh(pin.PseudoInertia.FromDynamicParameters(pi).toMatrix()).min())
        ok = bool(pi[0] > 0 and eig > 0)
        out["bodies"][body] = {"mass": float(pi[0]), "pseudo_inertia_min_eig": eig, "consistent": ok}
        out["consistent"] &= ok
    for name in names:
        joint, _, attr = name.rpartition(".")
        if attr in JOINT:
            ok = bool(values[index[name]] >= -1e-9)
            out["joints"].setdefault(joint, {})[attr] = float(values[index[name]])
            out["consistent"] &= ok
    return out
