"""Many environments of one robot on `mujoco.batch.Batch`, each with its own Params.

    sim = Sim(load_robot("littledog"), num_envs=512, seed=0)
    sim.apply(ParameterSet.from_dict({"body/trunk/mass": "*1.2"}), ids=[0, 1])
    sim.reset()                      # nominal keyframe, parameter hooks, set_const
    sim.step(targets)                # (num_envs, nu) controls, control_decimation substeps
    sim.qpos, sim.qvel               # live (num_envs, nq) / (num_envs, nv) views

Per-environment values live in the batch's expanded model fields (`Batch.expand`) and
are written only through `robots.params.Param`, always from nominal values, so resets
never compound. After writes that mj_setConst reads, `set_const` runs only for the
environments written (it costs 15–35 ms per call on a quadruped). `pinned(pset)` is a
reset hook that writes a ParameterSet after the hooks before it (a DR's): the `set=` of
training; `read_set(sim, pset)` reads its Params back, for results.

Per-environment terrain: give `terrain` a list of TerrainSpecs (one per environment);
each distinct board compiles once and the batch runs each environment on its board's
model (`Batch.set_models`). Expanded fields are unavailable then, so Params are written
into per-environment model copies instead (same API, slower writes). `set_boards(ids,
boards)` moves environments to other boards (a terrain curriculum): a copy of the
board's compiled model each, written by the next `reset`'s hooks; `add_boards` compiles
boards ahead, so that the ground lookup's table is built once.

Divergence: MuJoCo resets a simulation whose state goes bad (NaN, huge velocity) and
counts a warning; `step` returns nothing but `diverged` holds the mask of environments
that diverged during the last step, so callers can end those episodes.
"""

from __future__ import annotations

import functools
import logging
import os
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from mujoco.batch import Batch

from robots.graph import NOMINAL_KEY, BodyGraph
from robots.params import Param, resolve
from transfer.parameter_set import ParameterSet
from transfer.terrain import compile_world, triangle_height

log = logging.getLogger(__name__)

# hook run on reset for the ids being reset, before set_const: (sim, ids, rng) -> None
ResetHook = Callable[["Sim", np.ndarray, np.random.Generator], None]
# hook run before every control step (pushes, disturbances): (sim, rng) -> None
StepHook = Callable[["Sim", np.random.Generator], None]
_BAD_STATE = [
    mujoco.mjtWarning.mjWARN_BADQPOS.value,
    mujoco.mjtWarning.mjWARN_BADQVEL.value,
    mujoco.mjtWarning.mjWARN_BADQACC.value,
]


def pinned(pset: ParameterSet) -> ResetHook:
    """A reset hook writing pset to the environments reset: after a DR's hooks, its Params keep pset's values.

    `s2r train set=...`: the Params it names are the user's in every environment, whatever
    the DR draws for them (relative entries are relative to the nominal model, as always).
    """
    resolved: dict[int, list] = {}

    def hook(sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        if id(sim.model) not in resolved:
            resolved.clear()
            resolved[id(sim.model)] = pset.resolved(sim.model)
        for param, values in resolved[id(sim.model)]:
            sim.write(param.address, values[None], ids)

    return hook


def read_set(sim: Sim, pset: ParameterSet, env: int = 0) -> dict[str, list]:
    """{address: values} of pset's Params as environment env simulates them: what results.json records of `set=`."""
    return {address: sim.read(address, np.array([env]))[0].tolist() for address in pset.values}



def usable_cores() -> int:
    """The cores this process may run on (a Slurm or Ray allocation, a taskset), not the machine's count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # no affinity on this platform (macOS)
        return os.cpu_count() or 1

class Sim:
    """num_envs simulations of graph's robot, stepped at the robot's control rate."""

    def __init__(
        self,
        graph: BodyGraph,
        num_envs: int,
        terrain=None,
        nthread: int | None = None,
        seed: int = 0,
        reset_hooks: Sequence[ResetHook] = (),
        step_hooks: Sequence[StepHook] = (),
        models: Sequence[mujoco.MjModel] | None = None,
    ):
        self.graph = graph
        self.num_envs = int(num_envs)
        self.decimation = graph.meta.control_decimation
        self.rng = np.random.default_rng(seed)
        self.reset_hooks = tuple(reset_hooks)
        self.step_hooks = tuple(step_hooks)
        boards = list(terrain) if isinstance(terrain, (list, tuple)) else None
        first = boards[0] if boards else terrain
        self.terrains = boards if boards is not None else [terrain] * self.num_envs
        self.model = compile_world(graph, first) if models is None else models[0]
        nthread = usable_cores() if nthread is None else nthread
        self.batch = Batch(self.model, self.num_envs, nthread)
        self._models: list[mujoco.MjModel] | None = None
        self._compiled: dict = {}  # board -> its compiled model (`set_boards`)
        self._heightmaps: dict = {}  # board -> its heights (`generate`), for the ground lookups
        if models is not None:
            self._use_models(list(models))
        elif boards is not None:
            self._use_boards(boards)
        self.key = self.model.key(NOMINAL_KEY).id
        self.qpos = self.batch.bind("qpos")
        self.qvel = self.batch.bind("qvel")
        self.ctrl = self.batch.bind("ctrl")
        self.time = self.batch.bind("time")
        self.qfrc_applied = self.batch.bind("qfrc_applied")
        self._params: dict[str, Param] = {}
        self._sets: dict[int, ParameterSet] = {}  # env -> ParameterSet in force
        self.diverged = np.zeros(self.num_envs, bool)
        self.reset()

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.model.opt.timestep) * self.decimation

    def param(self, address: str) -> Param:
        """The resolved Param at address (resolved once, then cached)."""
        if address not in self._params:
            self._params[address] = resolve(address, self.model)
        return self._params[address]

    def write(self, address: str, values: np.ndarray, ids: np.ndarray | None = None) -> None:
        """Absolute values, broadcastable to (len(ids), n, width), for ids (default all)."""
        param = self.param(address)
        if self._models is None:
            param.write(self.batch, values, ids)
            return
        sel = np.arange(self.num_envs) if ids is None else np.asarray(ids)
        values = np.broadcast_to(values, (len(sel), len(param.names), param.width))
        for k, env in enumerate(sel):
            param.write_model(self._models[env], values[k])

    def read(self, address: str, ids: np.ndarray | None = None) -> np.ndarray:
        """(len(ids), n, width) values of a Param as each environment simulates them."""
        param = self.param(address)
        if self._models is None:
            return param.read(self.batch, ids)
        sel = np.arange(self.num_envs) if ids is None else np.asarray(ids)
        return np.stack([param.nominal(self._models[e]) for e in sel])

    def nominal(self, address: str) -> np.ndarray:
        return self.param(address).nominal(self.model)

    def apply(self, pset: ParameterSet, ids: np.ndarray | None = None) -> None:
        """Write a ParameterSet (relative entries against nominal) to ids, then set_const."""
        sel = np.arange(self.num_envs) if ids is None else np.asarray(ids)
        for param, values in pset.resolved(self.model):
            self._params.setdefault(param.address, param)
            self.write(param.address, values[None], sel)
        for env in sel:
            self._sets[int(env)] = pset
        self.set_const(sel)

    def set_const(self, ids: np.ndarray) -> None:
        if self._models is None:
            self.batch.set_const(np.asarray(ids))
            return
        for env in ids:  # the models share one layout, so one scratch MjData serves all
            mujoco.mj_setConst(self._models[env], self._scratch)
        self.batch.set_models(self._models)

    def reset(self, ids: np.ndarray | None = None) -> None:
        """Nominal keyframe for ids; reset hooks (DR) write Params; set_const; forward."""
        sel = np.arange(self.num_envs) if ids is None else np.asarray(ids, dtype=np.int64)
        if not len(sel):
            return
        stage = mujoco.mjtStage.mjSTAGE_NONE.value
        self.batch.reset(sel, keyframe=np.full(len(sel), self.key), stage=stage)
        if self.reset_hooks:
            for hook in self.reset_hooks:
                hook(self, sel, self.rng)
            self.set_const(sel)
        self.batch.forward(sel)
        self.diverged[sel] = False

    def step(self, ctrl: np.ndarray | None = None) -> None:
        """Write controls (num_envs, nu) if given, then control_decimation substeps."""
        if ctrl is not None:
            self.ctrl[:] = ctrl
        for hook in self.step_hooks:
            hook(self, self.rng)
        # MuJoCo resets a diverged simulation and counts a warning: clear the counts so
        # that every divergence, not only the first, shows in this step's mask
        self.batch.warning[:, _BAD_STATE, 1] = 0
        self.batch.step(nstep=self.decimation)
        self.diverged = self._bad_counts() > 0
        if self.diverged.any():
            ids = np.flatnonzero(self.diverged)
            log.warning("simulation diverged in %d env(s) (first: %d); MuJoCo reset them", len(ids), ids[0])

    def add_boards(self, boards: Sequence) -> None:
        """Compile boards (TerrainSpecs) for later `set_boards`, and add them to the ground lookup."""
        if self._models is None:
            raise ValueError("Sim.add_boards: this Sim has one model for all environments; build it with "
                             "terrain=[...] (a board per environment) to change boards")
        new = [b for b in dict.fromkeys(boards) if b not in self._compiled]
        for board in new:
            self._compiled[board] = compile_world(self.graph, board)
        if new:
            self._invalidate_boards()

    def set_boards(self, ids: np.ndarray, boards: Sequence) -> None:
        """Run environments ids on boards (one TerrainSpec each) from their next `reset` on.

        Each gets a fresh copy of its board's compiled model; the reset hooks write its
        Params, as they do on every reset.
        """
        ids = np.asarray(ids, dtype=np.int64)
        if len(ids) != len(boards):
            raise ValueError(f"Sim.set_boards: {len(ids)} ids for {len(boards)} boards")
        self.add_boards(boards)
        assert self._models is not None
        for env, board in zip(ids, boards):
            self._models[env] = self._compiled[board].__copy__()
            self.terrains[env] = board
        self.batch.set_models(self._models)
        flat = self.__dict__.get("_flat_boards")
        if flat is not None and all(b in flat[6] for b in boards):  # the table has them: move the starts
            flat[1][ids] = [flat[6][b] for b in boards]
            self.__dict__.pop("_board_groups", None)
        else:
            self._invalidate_boards()

    def _invalidate_boards(self) -> None:
        for name in ("_flat_boards", "_board_groups"):
            self.__dict__.pop(name, None)

    def raw_twin(self) -> Batch:
        """A bare `mujoco.batch.Batch` simulating every environment's model as this Sim does
        (its per-environment Params and boards), in this Sim's current state: the same
        physics without the framework, for benchmarks."""
        from mujoco.batch import MODEL_FIELDS

        twin = Batch(self.model, self.num_envs, self.batch.nthread)
        if self._models is not None:
            twin.set_models(self._models)
        else:
            for name in MODEL_FIELDS:
                values = self.batch.expanded(name)
                if values is not None:
                    twin.expand(name)[:] = values
        twin.reset(keyframe=np.full(self.num_envs, self.key))
        self.copy_state_to(twin)
        return twin

    def copy_state_to(self, batch: Batch) -> None:
        """Write this Sim's qpos, qvel, act and controls into batch (of as many simulations)."""
        for name in ("qpos", "qvel", "act", "ctrl", "time"):
            batch.bind(name)[:] = self.batch.bind(name)
        batch.forward(np.arange(self.num_envs))

    def data(self, env: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Environment env as a plain (MjModel, MjData), forwarded, for rendering or checks."""
        model = self.batch.get_model(env)
        data = self.batch.get_data(env)
        mujoco.mj_forward(model, data)
        return model, data

    def ground_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height [m] under world points (..., n) of each environment."""
        from transfer.terrain import height_at

        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        if self._flat_boards is not None:  # (..., n) -> rows (n, points) -> back
            rows = [np.moveaxis(np.broadcast_to(v, shape), -1, 0).reshape(self.num_envs, -1) for v in (x, y)]
            return np.moveaxis(self.ground_height_rows(*rows).reshape(shape[-1:] + shape[:-1]), 0, -1)
        out = np.zeros(shape)
        for board, (ids, h) in self._board_groups.items():
            out[..., ids] = height_at(h, board, np.broadcast_to(x, shape)[..., ids], np.broadcast_to(y, shape)[..., ids])
        return out

    def ground_height_rows(self, x: np.ndarray, y: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
        """Ground height [m] under world points (num_envs, P): row e on environment e's board
        (with ids, (len(ids), P): row j on environment ids[j]'s).

        The same triangles as `ground_height`, in one indexed read of every board's
        heights (a flat array with a zero board for environments on the plane) where all
        boards share one grid; otherwise `ground_height`.
        """
        flat = self._flat_boards
        if flat is None:
            if ids is not None:
                full = np.zeros((self.num_envs, x.shape[1]))
                fx, fy = full.copy(), full.copy()
                fx[ids], fy[ids] = x, y
                return self.ground_height(fx.T, fy.T).T[ids]
            return self.ground_height(x.T, y.T).T
        heights, start, ncol, nrow, (half_x, half_y), (sx, sy), _ = flat
        u = (x + half_x) * sx
        v = (y + half_y) * sy
        c = np.clip(np.floor(u), 0, ncol - 2)
        r = np.clip(np.floor(v), 0, nrow - 2)
        fu = np.clip(u - c, 0.0, 1.0)
        fv = np.clip(v - r, 0.0, 1.0)
        idx = (r * ncol + c).astype(np.intp)
        idx += (start if ids is None else start[ids])[:, None]
        corners = heights.take(idx), heights.take(idx + 1), heights.take(idx + ncol), heights.take(idx + (ncol + 1))
        return triangle_height(*corners, fu, fv)

    @functools.cached_property
    def _flat_boards(self):
        """(flat heights, start index per env, ncol, nrow, half sizes, cells per m, {board: start}) if the
        boards in use and those added (`add_boards`) share a grid."""
        groups = self._board_groups
        boards = list(dict.fromkeys([*groups, *(b for b in self._compiled if b.kind != "flat")]))
        if not boards or len({(b.size_m, b.resolution_m) for b in boards}) != 1:
            return None
        maps = [self._heightmap(b) for b in boards]
        nrow, ncol = maps[0].shape
        length, width = boards[0].size_m
        # float32, as MuJoCo stores a heightfield: half the memory traffic of a scan of 512 boards
        heights = np.concatenate([*(m.ravel() for m in maps), np.zeros(nrow * ncol)]).astype(np.float32)
        offsets = {b: i * nrow * ncol for i, b in enumerate(boards)}
        for b in self._compiled:  # plane boards read the zero board at the end
            offsets.setdefault(b, len(boards) * nrow * ncol)
        start = np.full(self.num_envs, len(boards) * nrow * ncol, dtype=np.intp)  # the zero board: the plane
        for b, (ids, _) in groups.items():
            start[ids] = offsets[b]
        return (heights, start, ncol, nrow, (length / 2, width / 2), ((ncol - 1) / length, (nrow - 1) / width),
                offsets)

    def _heightmap(self, board) -> np.ndarray:
        from transfer.terrain import generate

        if board not in self._heightmaps:
            self._heightmaps[board] = generate(board)
        return self._heightmaps[board]

    @functools.cached_property
    def _scratch(self) -> mujoco.MjData:
        return mujoco.MjData(self.model)

    @functools.cached_property
    def _board_groups(self) -> dict:
        """board -> (env ids on it, its heightmap), for non-flat boards."""
        groups: dict = {}
        for env, board in enumerate(self.terrains):
            if board is not None and board.kind != "flat":
                groups.setdefault(board, []).append(env)
        return {b: (np.array(ids), self._heightmap(b)) for b, ids in groups.items()}

    def nominal_base_pos(self, body: str) -> np.ndarray:
        """World position of body in the nominal keyframe, (3,)."""
        import mujoco as mj

        data = mj.MjData(self.model)
        mj.mj_resetDataKeyframe(self.model, data, self.key)
        mj.mj_kinematics(self.model, data)
        return data.body(body).xpos.copy()

    def _bad_counts(self) -> np.ndarray:
        return self.batch.warning[:, _BAD_STATE, 1].sum(axis=1)

    def _use_boards(self, boards: list) -> None:
        if len(boards) != self.num_envs:
            raise ValueError(f"terrain list has {len(boards)} boards for {self.num_envs} environments")
        for board in boards:
            if board not in self._compiled:
                self._compiled[board] = compile_world(self.graph, board)
        self._use_models([self._compiled[b] for b in boards])

    def _use_models(self, models: list[mujoco.MjModel]) -> None:
        if len(models) != self.num_envs:
            raise ValueError(f"{len(models)} models for {self.num_envs} environments")
        # every environment owns a copy, so its Params can differ from its neighbours'
        self._models = [m.__copy__() for m in models]
        self.batch.set_models(self._models)
