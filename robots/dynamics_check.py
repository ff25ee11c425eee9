"""Check that MuJoCo and Pinocchio see the same rigid-body dynamics, and sane limits.

  report = check_dynamics(spec, nstates=20, rng=np.random.default_rng(0))
  for line in report.summary_lines():
      logger.info(line)
  assert report.ok(tol=1e-6)
  problems = check_limits(spec.compile(), nominal_qpos=None)

What is compared, at random states (joint positions within limits, uniform base
orientation, standard-normal velocities [rad/s, m/s]): total mass, the joint-space mass
matrix M(q) and the bias forces b(q, qvel) (gravity + Coriolis/centrifugal; passive and
contact forces are not part of either). Everything is compared in MuJoCo's coordinates,
MuJoCo being the reference (the denominator of the relative error):

  v = T(q) qvel                      T orthogonal (robots.pinocchio_bridge), so
  M_mj = T^T M_pin T                 from 1/2 qvel^T M_mj qvel = 1/2 v^T M_pin v
  b_mj = T^T rnea(q, v, dT/dt qvel)  from M_pin (T qacc + dT/dt qvel) + b_pin = tau_pin,
                                     multiplied by T^T, with qfrc = T^T tau_pin.

dT/dt qvel is -w x v_local on the free flyer's linear part: a body moving at constant
world velocity has a changing local velocity. ``nonLinearEffects(q, v)`` = rnea(q, v, 0)
therefore misses M_pin dT/dt qvel and disagrees with qfrc_bias whenever the base spins.
pin 4.1's crba and rnea include ``model.armature``, as MuJoCo's M does dof_armature;
adding the armature again double-counts it. crba fills only the upper triangle of M.

Relative error of one state: max|A - B| / max(max|B|, 1e-9), B MuJoCo's; the report
keeps the largest over the states. Pinocchio's total mass includes the inertia welded to
its universe joint (bodies fixed to the world), which ``pin.computeTotalMass`` leaves
out but ``mj_getTotalmass`` counts.
"""

from __future__ import annotations

import dataclasses
import logging

import mujoco
import numpy as np

from robots.pinocchio_bridge import PinocchioRobot, import_pinocchio, joint_name, to_pinocchio

logger = logging.getLogger(__name__)

_TINY = 1e-9
_FREE, _BALL = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)


@dataclasses.dataclass(frozen=True)
class DynamicsReport:
    """Agreement of MuJoCo and Pinocchio on one robot.

    Attributes:
        total_mass_mujoco: sum of body masses [kg].
        total_mass_pinocchio: sum of the model's inertias, universe included [kg].
        mass_rel_error: |difference of the total masses| / MuJoCo's.
        mass_matrix_rel_error: largest relative error of M(q) over the states.
        bias_rel_error: largest relative error of the bias forces over the states.
        nstates: number of random states compared.
    """

    total_mass_mujoco: float
    total_mass_pinocchio: float
    mass_rel_error: float
    mass_matrix_rel_error: float
    bias_rel_error: float
    nstates: int

    def ok(self, tol: float = 1e-6) -> bool:
        """True if every relative error is at most tol (False for NaN)."""
        errors = (self.mass_rel_error, self.mass_matrix_rel_error, self.bias_rel_error)
        return all(err <= tol for err in errors)

    def summary_lines(self, tol: float = 1e-6) -> list[str]:
        """One line per quantity, each marked ok or FAIL against tol."""

        def mark(err: float) -> str:
            return "ok  " if err <= tol else "FAIL"

        return [
            f"{mark(self.mass_rel_error)} total mass: MuJoCo {self.total_mass_mujoco:.6g} kg, "
            f"Pinocchio {self.total_mass_pinocchio:.6g} kg (rel. error {self.mass_rel_error:.1e})",
            f"{mark(self.mass_matrix_rel_error)} mass matrix M(q): max rel. error "
            f"{self.mass_matrix_rel_error:.1e} over {self.nstates} states",
            f"{mark(self.bias_rel_error)} bias forces (gravity + Coriolis): max rel. error "
            f"{self.bias_rel_error:.1e} over {self.nstates} states",
        ]


def check_dynamics(spec: mujoco.MjSpec, nstates: int = 20, *, rng: np.random.Generator) -> DynamicsReport:
    """Compiles ``spec`` (not modified) in both engines and compares them."""
    return compare_dynamics(spec.copy().compile(), to_pinocchio(spec), nstates, rng=rng)


def compare_dynamics(
    model: mujoco.MjModel, robot: PinocchioRobot, nstates: int = 20, *, rng: np.random.Generator
) -> DynamicsReport:
    """Compares a compiled MjModel with a Pinocchio model of it (however that was built).

    Args:
        model: the MuJoCo model, the reference.
        robot: the Pinocchio model with its coordinate maps, e.g. from ``to_pinocchio``
            or ``PinocchioRobot.from_models(model, pin.buildModelFromUrdf(...))``.
        nstates: number of random states.
        rng: source of the random states.

    Returns:
        The report; see the module docstring for the error measure.
    """
    if nstates < 1:
        raise ValueError(f"nstates must be at least 1, got {nstates}")
    data = mujoco.MjData(model)
    pin_data = robot.model.createData()
    m_err = b_err = 0.0
    for _ in range(nstates):
        qpos, qvel = random_state(model, rng)
        m_state, b_state = state_errors(model, data, robot, pin_data, qpos, qvel)
        m_err, b_err = max(m_err, m_state), max(b_err, b_state)
    mass_mj = float(np.sum(model.body_mass[1:]))
    mass_pin = float(sum(inertia.mass for inertia in robot.model.inertias))
    report = DynamicsReport(
        total_mass_mujoco=mass_mj,
        total_mass_pinocchio=mass_pin,
        mass_rel_error=abs(mass_mj - mass_pin) / max(mass_mj, _TINY),
        mass_matrix_rel_error=m_err,
        bias_rel_error=b_err,
        nstates=nstates,
    )
    logger.debug("dynamics check: %s", report)
    return report


def state_errors(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot: PinocchioRobot,
    pin_data,
    qpos: np.ndarray,
    qvel: np.ndarray,
) -> tuple[float, float]:
    """Relative errors (M, bias) at one state; ``data`` and ``pin_data`` are scratch."""
    pin = import_pinocchio()
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    m_mj = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m_mj)

    q = robot.q_from_mujoco(qpos)
    v = robot.v_from_mujoco(qpos, qvel)
    m_pin = pin.crba(robot.model, pin_data, q)
    m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
    tau = pin.rnea(robot.model, pin_data, q, v, robot.velocity_drift(qpos, qvel))
    return (
        _rel_error(robot.matrix_to_mujoco(qpos, m_pin), m_mj),
        _rel_error(robot.tau_to_mujoco(qpos, tau), data.qfrc_bias),
    )


def random_state(model: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel): limited hinges/slides uniform in range, unlimited hinges in [-pi, pi],
    unlimited slides qpos0 +- 0.5 m, free/ball quaternions uniform, qvel standard normal."""
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        adr, jtype = model.jnt_qposadr[j], int(model.jnt_type[j])
        if jtype == _FREE:
            qpos[adr : adr + 3] += rng.uniform(-1.0, 1.0, 3)
            qpos[adr + 3 : adr + 7] = _random_quat(rng)
        elif jtype == _BALL:
            qpos[adr : adr + 4] = _random_quat(rng)
        elif model.jnt_limited[j]:
            qpos[adr] = rng.uniform(*model.jnt_range[j])
        elif jtype == _HINGE:
            qpos[adr] = rng.uniform(-np.pi, np.pi)
        else:
            qpos[adr] += rng.uniform(-0.5, 0.5)
    return qpos, rng.standard_normal(model.nv)


def check_limits(model: mujoco.MjModel, nominal_qpos: np.ndarray | None = None) -> list[str]:
    """Lists limit problems, one line each; empty if none.

    Flags a nominal pose outside a joint's range (hinge, slide, ball), and actuators
    without a force limit (neither forcerange nor the joint's actuatorfrcrange) or
    without a ctrl limit.

    Args:
        model: the compiled robot.
        nominal_qpos: (nq,) nominal pose; None checks ``model.qpos0`` (springref aside,
            the pose the model is written in).

    Raises:
        ValueError: if nominal_qpos does not have shape (nq,).
    """
    qpos = model.qpos0 if nominal_qpos is None else np.asarray(nominal_qpos, dtype=float)
    if qpos.shape != (model.nq,):
        raise ValueError(f"nominal_qpos has shape {qpos.shape}, expected (nq,) = ({model.nq},)")
    problems = []
    for j in range(model.njnt):
        if not model.jnt_limited[j]:
            continue
        adr, jtype, (lo, hi) = model.jnt_qposadr[j], int(model.jnt_type[j]), model.jnt_range[j]
        name = joint_name(model, j)
        if jtype == _BALL:
            quat = qpos[adr : adr + 4] / np.linalg.norm(qpos[adr : adr + 4])
            angle = 2.0 * np.arccos(min(abs(quat[0]), 1.0))
            if angle > hi:
                problems.append(
                    f"joint {name!r}: nominal rotation {angle:.4g} rad exceeds its limit {hi:.4g} rad"
                )
        elif jtype != _FREE and not lo <= qpos[adr] <= hi:
            unit = "rad" if jtype == _HINGE else "m"
            problems.append(
                f"joint {name!r}: nominal qpos {qpos[adr]:.4g} {unit} outside its range [{lo:.4g}, {hi:.4g}]"
            )
    for a in range(model.nu):
        name = model.actuator(a).name or f"actuator{a}"
        target = model.actuator_trnid[a, 0]
        on_joint = model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        if not model.actuator_forcelimited[a] and not (on_joint and model.jnt_actfrclimited[target]):
            hint = f" or actuatorfrcrange on joint {joint_name(model, target)!r}" if on_joint else ""
            problems.append(f"actuator {name!r}: no force limit (set forcerange{hint})")
        if not model.actuator_ctrllimited[a]:
            problems.append(f"actuator {name!r}: no ctrl limit (set ctrlrange)")
    return problems


def _random_quat(rng: np.random.Generator) -> np.ndarray:
    quat = rng.standard_normal(4)  # normalized Gaussian: uniform on SO(3)
    return quat / np.linalg.norm(quat)


def _rel_error(actual: np.ndarray, reference: np.ndarray) -> float:
    return float(
        np.max(np.abs(actual - reference), initial=0.0) / max(np.max(np.abs(reference), initial=0.0), _TINY)
    )
