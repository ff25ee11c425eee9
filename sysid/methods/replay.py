"""Window replays as a mujoco.sysid residual: our Params in its ParameterDict.

    replay = Replay(problem, nthread=2)
    pdict = replay.parameters({"body/trunk/mass": 2.0, ...}, free=["body/trunk/mass"])
    r = replay.residual(pdict)                       # (N,) weighted residual at pdict's values
    R = replay.residual(pdict, x=columns)            # (N, k): one column per candidate
    opt, result = mjs.optimize(pdict, replay.residual_fn, optimizer="mujoco", ...)

The residual of every window: predicted vs logged state at the logged rows, positions
in the tangent space (quaternion errors as rotation vectors), divided by the sensor
noise std (`problem.noise`); where the window has an initial-state basis, its prior
appended and those directions projected out, times the window's weight
(`sysid.methods.shooting`). Each window replays from its initial state (qpos, qvel,
time and the rebuilt control history, `sysid.data.initial_state`) under the logged
commands held over the physics steps of each row, in a model that is a copy of the
problem's compiled model with every Param written by `robots.params.Param.write_model`,
then mj_setConst (`build_model`): the same code path as DR and targets, so a kp is
gainprm and biasprm, a delay is actuator_delay, and no spec recompiles.

Two paths compute it, to the same bits:

- `residual_fn` (what the fits use): each candidate's model built once, the
  trajectories of every window and candidate of a call rolled out together
  (`sysid.methods.batch`), the errors computed over all of them at once; the weighted
  errors of columns seen since the states last changed come from a cache keyed by the
  numbers the model is built from (`written`): a Jacobian at the point where one step
  of the fit stopped, asked for again by the next, or after a new projection;
- `mjs_residual_fn`: mujoco.sysid's `build_residual_fn` over `sequences`, one
  `ModelSequences` per episode whose sequences are the windows (the commands held
  per physics step, so `resample_true=False`: its default linear resampling would
  smear the zero-order-hold set-points), the logged qpos/qvel as "measured" signals
  named by its state mappings, rolled out one window per call (`custom_rollout`, on a
  persistent thread pool) with `modify_residual`. Its report
  (`return_pred_all=True`, `sysid.report`) goes this way.

The residual reads the windows' `states`, `basis`, `prior` and `weight` as of the last
`rebuild()`. The Parameters' values are the fitted numbers divided by `FitParam.scale`,
so every unknown is near 1 and a relative finite-difference step means the same for
all (`jacobian`: central secants over 1 %, given to mujoco.minimize as its Jacobian);
`numbers()` converts back. The models hold the values; nothing in the problem is
modified.
"""

from __future__ import annotations

import contextlib
from collections import OrderedDict
from collections.abc import Iterator, Mapping, Sequence

import mujoco
import numpy as np
from mujoco import rollout

from sysid import data
from sysid.backend import mujoco_sysid
from sysid.methods.batch import WindowBatch
from sysid.problem import SysidProblem

_FREE, _BALL = mujoco.mjtJoint.mjJNT_FREE.value, mujoco.mjtJoint.mjJNT_BALL.value
SECANT = 1e-2
"""Half-step of the Jacobians, relative to each value (`Replay.jacobian`)."""
CACHE_BYTES = 64 << 20
"""Weighted errors kept for reuse (`Replay.residual_fn`), least recently used dropped first."""


class Replay:
    """The problem's windows, ready for mujoco.sysid (see the module docstring)."""

    def __init__(self, problem: SysidProblem, nthread: int = 1):
        self.mjs = mujoco_sysid()
        self.problem = problem
        self.nthread = max(1, int(nthread))
        model = problem.model
        qpos_map, qvel_map, _, _ = self.mjs.TimeSeries.compute_all_state_mappings(model)
        # one mapping object for predicted and measured (mujoco.sysid compares them), one
        # column per entry: its report's SignalReport sizes its subplot grid by entries, not
        # columns, and fails on a free joint's 7-wide qpos
        self.mapping = {f"{name}[{k}]" if len(idx) > 1 else name: (kind, np.array([i]))
                        for name, (kind, idx) in (qpos_map | qvel_map).items() for k, i in enumerate(idx)}
        self.error = _TangentError(model)
        self.sigma = np.concatenate([np.full(model.nv, problem.noise.qpos), np.full(model.nv, problem.noise.qvel)])
        self.windows = [w for e in range(len(problem.episodes)) for w in problem.windows if w.episode == e]
        """Windows in the order mujoco.sysid stacks their residuals: episode by episode."""
        scratch = mujoco.MjData(model)
        self.logged = [data.initial_state(model, scratch, problem.episodes[w.episode], w.start) for w in self.windows]
        """Each window's initial state as logged (mjSTATE_FULLPHYSICS)."""
        self.states = list(self.logged)
        """Each window's initial state as the fit estimates it (`sysid.methods.shooting`)."""
        self.basis: list[np.ndarray | None] = [None] * len(self.windows)
        """Per window, an orthonormal basis of the directions to project out, or None."""
        self.prior: list[np.ndarray] = [np.zeros(2 * model.nv) for _ in self.windows]
        """Per window, (estimated - logged initial state) / noise, in velocity coordinates."""
        self.weight: list[float] = [1.0] * len(self.windows)
        """Per window, the weight of its residual (robust down-weighting, `shooting`)."""
        self.smooth_delay = False
        """Read delayed controls with linear interpolation (a smooth surrogate, `trajectory`)."""
        self._delayed = np.unique(np.concatenate(
            [[model.actuator(n).id for n in fp.param.names] for fp in problem.params if fp.param.attr == "delay"] or [[]]
        )).astype(int)
        self._data = mujoco.MjData(model)
        self.batch = WindowBatch(problem, self.windows, self.nthread)
        """The windows' rollouts, all in one call (`sysid.methods.batch`)."""
        self.measured = [np.hstack(data.measured(problem.episodes[w.episode], w)[1:]) for w in self.windows]
        """Per window, the logged (rows, nq + nv) qpos, qvel after its first row."""
        self.cache_hits = 0
        """Residual columns `residual_fn` did not roll out: from its cache, or repeated in a call."""
        self._cache: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._starts = np.empty(0)
        self.rebuild()

    def parameters(self, numbers: Mapping[str, float], free: Sequence[str]):
        """A mujoco.sysid ParameterDict at numbers, with only `free` addresses unfrozen."""
        pdict = self.mjs.ParameterDict()
        for fp in self.problem.params:
            pdict.add(self.mjs.Parameter(
                fp.address,
                nominal=numbers[fp.address] / fp.scale,
                min_value=fp.lower / fp.scale,
                max_value=fp.upper / fp.scale,
                frozen=fp.address not in free,
            ))
        return pdict

    def numbers(self, pdict) -> dict[str, float]:
        """{address: fitted number [Param units, or factor]} of a ParameterDict."""
        return {fp.address: float(pdict[fp.address].value[0]) * fp.scale for fp in self.problem.params}

    def residual(self, pdict, x: np.ndarray | None = None) -> np.ndarray:
        """(N,) residual at pdict's values, or (N, k) for k columns x of its free values."""
        x = pdict.as_vector() if x is None else x
        residuals, _, _ = self.residual_fn(x, pdict)
        return np.concatenate(residuals, axis=0)

    def jacobian(self, pdict, x: np.ndarray | None = None, h: float = SECANT, central: bool = True,
                 r: np.ndarray | None = None) -> np.ndarray:
        """(N, p) secants over h max(1, |x_i|) of each free scaled value (central: +-h).

        A secant over about 1 % of each value, not a 1e-6 step: with contacts the residual is
        rough at small scales (a touch-down a physics step earlier), and a Jacobian from a
        tiny step swings by 10x between step sizes (armature 160 to 5000 in a probe), taking
        the optimizer's steps and the intervals with it. Forward (p rollouts, given the
        residual r at x) for the optimizer's steps, central (2p) for intervals; one-sided
        at a bound. pdict keeps the values x.
        """
        x = pdict.as_vector() if x is None else np.asarray(x, float).reshape(-1)
        lower, upper = pdict.get_bounds()
        step = h * np.maximum(1.0, np.abs(x))
        hi, lo = np.minimum(x + step, upper), np.maximum(x - step, lower)
        p = len(x)
        idx = np.arange(p)
        up, down = np.repeat(x[:, None], p, axis=1), np.repeat(x[:, None], p, axis=1)
        up[idx, idx], down[idx, idx] = hi, lo
        try:
            if central or r is None:
                res = self.residual(pdict, np.hstack([up, down]))
                return (res[:, :p] - res[:, p:]) / (hi - lo)
            moved = np.where(hi > x, hi, lo)
            cols = np.repeat(x[:, None], p, axis=1)
            cols[idx, idx] = moved
            res = self.residual(pdict, cols)
            return (res - np.asarray(r).reshape(-1, 1)) / (moved - x)
        finally:  # the residual leaves pdict at its last column
            pdict.update_from_vector(x)

    def build_model(self, pdict, spec: mujoco.MjSpec | None = None) -> mujoco.MjModel:
        """mujoco.sysid BuildModelFn: the problem's model with every Param's value written."""
        model = self.problem.model.__copy__()
        for fp, number in zip(self.problem.params, self.written(pdict)):
            fp.param.write_model(model, fp.values(number))
        if self.smooth_delay and len(self._delayed):
            model.actuator_history[self._delayed, 1] = 1  # mjtInterp linear
        mujoco.mj_setConst(model, self._data)
        return model

    def written(self, pdict) -> tuple[float, ...]:
        """The number `build_model` writes for each Param: with `smooth_delay`, all its model depends on."""
        return tuple(float(pdict[fp.address].value[0]) * fp.scale for fp in self.problem.params)

    def residual_fn(self, x, pdict, **kwargs):
        """mujoco.sysid residual_fn: ([residual of each window], [], []) at x, (p,) or (p, k) columns.

        Each window's residual is (L,) for a vector x, (L, k) for columns, as mujoco.sysid's;
        pdict is left at the last column, as mujoco.sysid leaves it. With
        `return_pred_all=True` (its report) this is `mjs_residual_fn`.
        """
        if kwargs:
            return self.mjs_residual_fn(x, pdict, **kwargs)
        x = np.asarray(x, dtype=float)
        cols = x.reshape(-1, 1) if x.ndim == 1 else x
        keys, fresh = [], {}
        for c in range(cols.shape[1]):
            pdict.update_from_vector(cols[:, c])
            keys.append((*self.written(pdict), self.smooth_delay))
            if keys[-1] not in self._cache and keys[-1] not in fresh:
                fresh[keys[-1]] = self.build_model(pdict)
        computed = dict(zip(fresh, self._errors(list(fresh.values()))))
        self.cache_hits += len(keys) - len(computed)
        for k in keys:
            if k in computed:
                self._cache[k] = computed[k]
            self._cache.move_to_end(k)
        out = np.stack([self._finish_all(self._cache[k]) for k in keys])  # (k, N)
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        ends = np.cumsum(self._lengths)
        if x.ndim == 1:
            return [out[0, e - n : e] for n, e in zip(self._lengths, ends)], [], []
        # (L, k) in mujoco.sysid's memory order (a transposed (k, L) array), which the
        # matrix products downstream see: BLAS rounds C- and F-ordered operands differently
        return [np.ascontiguousarray(out[:, e - n : e]).T for n, e in zip(self._lengths, ends)], [], []

    def errors(self, models: Sequence[mujoco.MjModel], starts: np.ndarray, which: np.ndarray) -> list[np.ndarray]:
        """Weighted errors (`weighted_error`) of window which[t] replayed from starts[t] under models[t]."""
        which = np.asarray(which, dtype=int)
        out: list[np.ndarray] = [np.empty(0)] * len(which)
        for part, pred in self.batch.predict(models, starts, which):
            meas = np.stack([self.measured[w] for w in which[part]])
            err = self.weighted_error(pred.reshape(-1, pred.shape[-1]), meas.reshape(-1, meas.shape[-1]))
            for t, e in zip(part, err.reshape(len(part), -1)):
                out[t] = e
        return out

    def _errors(self, models: list[mujoco.MjModel]) -> list[np.ndarray]:
        """(sum of rows * 2 nv,) weighted errors of every window under each model, rolled out together."""
        nwin = len(self.windows)
        out = np.empty((len(models), int(self._rows_at[-1])))
        trajectories = [m for m in models for _ in range(nwin)]
        errors = self.errors(trajectories, np.tile(self._starts, (len(models), 1)), np.tile(np.arange(nwin), len(models)))
        for t, e in enumerate(errors):
            c, w = divmod(t, nwin)
            out[c, self._rows_at[w] : self._rows_at[w + 1]] = e
        return list(out)

    def _finish_all(self, errors: np.ndarray) -> np.ndarray:
        """(N,) residual from the windows' weighted errors (`_errors`)."""
        return np.concatenate([self._finish(w, errors[self._rows_at[w] : self._rows_at[w + 1]])
                               for w in range(len(self.windows))])

    def _finish(self, w: int, res: np.ndarray) -> np.ndarray:
        """Window w's weighted error with its prior appended, projected, and weighted."""
        basis = self._basis[w]
        if basis is not None:
            res = np.concatenate([res, self._prior[w]])
            res = res - basis @ (basis.T @ res)
        if self._weight[w] != 1.0:
            res = res * np.sqrt(self._weight[w])
        return res

    def modify_residual(self, params, predicted, measured, model, return_pred_all, state=None, **_):
        """mujoco.sysid ModifyResidualFn (`mjs_residual_fn`): window w's residual (`_finish`)."""
        w = self._index[id(measured)]
        pred = self.predicted_rows(state, len(measured.times))
        res = self._finish(w, self.weighted_error(pred, measured.data))
        ts = self.mjs.TimeSeries(measured.times, pred, self.mapping)
        return res, ts, self.mjs.TimeSeries(measured.times, measured.data, self.mapping)

    def predicted_rows(self, state: np.ndarray, rows: int) -> np.ndarray:
        """(rows, nq + nv) qpos, qvel at the logged rows, from (nstep, nstate) rollout states."""
        at = self.problem.substeps * np.arange(1, rows + 1) - 1
        model = self.problem.model
        return state[at, 1 : 1 + model.nq + model.nv]

    def weighted_error(self, pred: np.ndarray, meas: np.ndarray) -> np.ndarray:
        """(rows * 2 nv,) (logged - predicted) / noise, positions in velocity coordinates."""
        nq = self.problem.model.nq
        err = np.hstack([self.error(pred[:, :nq], meas[:, :nq]), meas[:, nq:] - pred[:, nq:]])
        return (err / self.sigma).ravel()

    def rebuild(self) -> None:
        """Take the current `states`, `basis`, `prior` and `weight` for the residuals from now on."""
        starts = np.array(self.states)
        if not np.array_equal(starts, self._starts):
            self._cache.clear()  # it holds weighted errors: a new basis, prior or weight keeps them
        self._starts = starts
        self._basis = list(self.basis)
        self._prior = [p.copy() for p in self.prior]
        self._weight = [float(w) for w in self.weight]
        self._lengths = [w.rows * len(self.sigma) + (0 if b is None else len(self._prior[i]))
                         for i, (w, b) in enumerate(zip(self.windows, self._basis))]
        self._rows_at = np.cumsum([0] + [w.rows * len(self.sigma) for w in self.windows])
        self._cache_size = CACHE_BYTES // (8 * max(int(self._rows_at[-1]), 1))
        self._sequences: list | None = None
        self._mjs_residual_fn = None

    @property
    def sequences(self) -> list:
        """mujoco.sysid's `ModelSequences`, one per episode, from the states of the last `rebuild`."""
        if self._sequences is None:
            self._sequences = self._build_sequences()
        return self._sequences

    @property
    def mjs_residual_fn(self):
        """mujoco.sysid's own residual over `sequences` (`build_residual_fn`, the module docstring)."""
        if self._mjs_residual_fn is None:
            fn = self.mjs.build_residual_fn(
                models_sequences=self.sequences,
                build_model=self.build_model,
                modify_residual=self.modify_residual,
                custom_rollout=_rollout,
                resample_true=False,
                n_threads=self.nthread,
            )

            def quiet(*args, **kwargs):
                with quiet_absl():
                    return fn(*args, **kwargs)

            self._mjs_residual_fn = quiet
        return self._mjs_residual_fn

    def _build_sequences(self) -> list:
        problem, model = self.problem, self.problem.model
        dt = model.opt.timestep
        self._index: dict[int, int] = {}
        sequences = []
        for e, ep in enumerate(problem.episodes):
            mine = [i for i, w in enumerate(self.windows) if w.episode == e]
            if not mine:
                continue
            controls, signals = [], []
            for i in mine:
                w = self.windows[i]
                ctrl = data.physics_ctrl(ep, w, problem.substeps)
                controls.append(self.mjs.TimeSeries(ep.signals["time"][w.start] + dt * np.arange(len(ctrl)), ctrl))
                times, qpos, qvel = data.measured(ep, w)
                signals.append(self.mjs.TimeSeries(times, np.hstack([qpos, qvel]), self.mapping))
                self._index[id(signals[-1])] = i
            with quiet_absl():  # one "missing sensors" warning per window otherwise
                sequences.append(self.mjs.ModelSequences(
                    f"log{e}", problem.spec, [f"rows{self.windows[i].start}" for i in mine],
                    [self._starts[i] for i in mine], controls, signals, allow_missing_sensors=True,
                ))
        return sequences


def _rollout(*, models, datas, control_signal, initial_states, param_dicts, rollout_signal_mapping,
             rollout_state_mapping, ctrl_mapping):
    """mujoco.sysid CustomRolloutFn: its own rollout, on a persistent thread pool.

    mujoco.sysid replays one window per call; starting a thread pool for each costs
    about a fifth of the time, so the pool is kept (`mujoco.rollout`'s persistent_pool).
    """
    from mujoco.sysid._src import trajectory as mjs_trajectory

    control, times = mjs_trajectory.timeseries2array(control_signal)
    states = mjs_trajectory.sequence2array(initial_states)
    state, sensordata = rollout.rollout(models, datas, states, control, persistent_pool=True)
    return mjs_trajectory.arrays2traj(models, states, control, times, state, sensordata,
                                      rollout_signal_mapping, rollout_state_mapping, ctrl_mapping)


class _TangentError:
    """meas - pred for qpos rows, in velocity coordinates: (rows, nq) x 2 -> (rows, nv)."""

    def __init__(self, model: mujoco.MjModel):
        self.nv = model.nv
        self.scalar_q, self.scalar_v, self.quats = [], [], []
        for j in range(model.njnt):
            q, v, kind = model.jnt_qposadr[j], model.jnt_dofadr[j], model.jnt_type[j]
            if kind == _FREE:
                self.scalar_q += [q, q + 1, q + 2]
                self.scalar_v += [v, v + 1, v + 2]
                self.quats.append((q + 3, v + 3))
            elif kind == _BALL:
                self.quats.append((q, v))
            else:
                self.scalar_q.append(q)
                self.scalar_v.append(v)

    def __call__(self, pred: np.ndarray, meas: np.ndarray) -> np.ndarray:
        out = np.zeros((len(pred), self.nv))
        out[:, self.scalar_v] = meas[:, self.scalar_q] - pred[:, self.scalar_q]
        for q, v in self.quats:
            out[:, v : v + 3] = rotation_vector(pred[:, q : q + 4], meas[:, q : q + 4])
        return out


def rotation_vector(q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """(rows, 3) rotation vectors r with q_to = q_from * exp(r) (local frame), wxyz quats."""
    w1, v1 = q_from[:, :1], q_from[:, 1:]
    w2, v2 = q_to[:, :1], q_to[:, 1:]
    # conj(q_from) * q_to
    w = w1 * w2 + np.sum(v1 * v2, axis=1, keepdims=True)
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    v = np.where(w < 0, -v, v)  # shortest way round
    s = np.linalg.norm(v, axis=1, keepdims=True)
    angle = 2 * np.arctan2(s, np.abs(w))
    return np.where(s > 1e-12, v * (angle / np.maximum(s, 1e-300)), 2 * v)


@contextlib.contextmanager
def quiet_absl() -> Iterator[None]:
    """mujoco.sysid logs through absl; keep its per-window warnings out of our output."""
    try:
        from absl import logging as absl_logging
    except ImportError:
        yield
        return
    level = absl_logging.get_verbosity()
    absl_logging.set_verbosity(absl_logging.ERROR)
    try:
        yield
    finally:
        absl_logging.set_verbosity(level)
