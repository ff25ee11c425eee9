"""Target logs as transitions, and the simulator they are replayed through.

    episodes, setup = load_logs(["target.mcap"], graph)        # read_log, one setup checked
    tr = Transitions.from_episodes(episodes)                    # (s_t, a_t, s_{t+1}) rows
    train, val = split_episodes(episodes, 0.2, rng)             # by episode, never by row
    sim = setup.sim(len(tr), step_hooks=[hook])                 # nominal (or identified) Sim

A transition is row t and row t+1 of one episode (transfer.rollouts: ctrl[t] acts from
time[t] to time[t+1]), with its time and the commands before it (the actuators' delay
history, `transfer.replay`), the previous command (ctrl[t−1]; ctrl[0] at t = 0) and the
foot contacts at t and t+1 when the log has them. `touchdown` / `liftoff` (M, feet) mark
transitions within `window` control steps of a foot's contact switching on / off, for
the diagnostics by contact mode.

`ReplaySetup` is what replaying needs besides the robot: the base of the recording
(`standing`, or `fixed`: the trunk welded, `transfer.excitation.fixed_base`), its
terrain board, and the ParameterSet of the simulator compared against (empty: nominal;
an identified.yaml of `s2r sysid`: the identified simulator, `identified_values`).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from robots.errors import UserError
from robots.graph import BodyGraph
from transfer.logs import read_log
from transfer.parameter_set import ParameterSet
from transfer.replay import log_world, rows_before
from transfer.rollouts import Episode
from transfer.sim import Sim, StepHook
from transfer.terrain import TerrainSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Transitions:
    """M logged transitions; arrays (M, ...) in float64 (see module docstring)."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    prev_ctrl: np.ndarray
    next_qpos: np.ndarray
    next_qvel: np.ndarray
    episode: np.ndarray  # (M,) index of the episode in the list given
    step: np.ndarray  # (M,) row t within it
    time: np.ndarray  # (M,) its logged time [s]
    hist_time: np.ndarray  # (M, H + 1) times of the H rows before it and its own (transfer.replay)
    hist_ctrl: np.ndarray  # (M, H + 1, nu) their commands: the actuators' delay history
    hist_len: np.ndarray  # (M,) how many of those H rows the log has
    contacts: np.ndarray | None = None  # (M, feet) bool at t
    next_contacts: np.ndarray | None = None
    touchdown: np.ndarray | None = None  # (M, feet) a touchdown within the window
    liftoff: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.qpos)

    @staticmethod
    def from_episodes(episodes: Sequence[Episode], window: int = 2) -> Transitions:
        parts: dict[str, list[np.ndarray]] = {}

        def add(name: str, value: np.ndarray) -> None:
            parts.setdefault(name, []).append(value)

        has_contacts = all("contacts" in ep.signals for ep in episodes)
        for i, ep in enumerate(episodes):
            s = {k: np.asarray(ep.signals[k], dtype=float) for k in ("qpos", "qvel", "ctrl")}
            t = ep.steps - 1
            if t < 1:
                continue
            for k in ("qpos", "qvel", "ctrl"):
                add(k, s[k][:-1])
            add("prev_ctrl", np.concatenate([s["ctrl"][:1], s["ctrl"][:-2]]))
            add("next_qpos", s["qpos"][1:])
            add("next_qvel", s["qvel"][1:])
            add("episode", np.full(t, i))
            add("step", np.arange(t))
            times = np.asarray(ep.signals["time"], dtype=float)
            add("time", times[:-1])
            h_time, h_ctrl, h_len = rows_before(times, s["ctrl"], np.arange(t))
            add("hist_time", h_time)
            add("hist_ctrl", h_ctrl)
            add("hist_len", h_len)
            if has_contacts:
                c = np.asarray(ep.signals["contacts"], dtype=bool)
                add("contacts", c[:-1])
                add("next_contacts", c[1:])
                add("touchdown", _near(c[1:] & ~c[:-1], window))
                add("liftoff", _near(~c[1:] & c[:-1], window))
        if not parts:
            raise UserError("the logs hold no transitions (every episode has fewer than 2 rows)")
        return Transitions(**{k: np.concatenate(v) for k, v in parts.items()})

    def subset(self, rows: np.ndarray) -> Transitions:
        """The transitions at rows (indices or a boolean mask)."""
        values: dict[str, Any] = {f.name: None if getattr(self, f.name) is None else getattr(self, f.name)[rows]
                                  for f in dataclasses.fields(self)}
        return Transitions(**values)


def _near(events: np.ndarray, window: int) -> np.ndarray:
    """(T, feet): True within `window` rows of an event (either side)."""
    out = events.copy()
    for k in range(1, window + 1):
        out[k:] |= events[:-k]
        out[:-k] |= events[k:]
    return out


def split_episodes(episodes: Sequence[Episode], fraction: float, rng: np.random.Generator
                   ) -> tuple[list[Episode], list[Episode]]:
    """(kept, held out): round(fraction·N) whole episodes held out, at least 1 of N ≥ 2."""
    n = len(episodes)
    k = min(n - 1, max(1, int(round(fraction * n)))) if n >= 2 and fraction > 0 else 0
    held = set(rng.permutation(n)[:k].tolist())
    return [e for i, e in enumerate(episodes) if i not in held], [e for i, e in enumerate(episodes) if i in held]


@dataclass(frozen=True)
class ReplaySetup:
    """The simulator a log is replayed through: robot variant, board, Params."""

    graph: BodyGraph
    terrain: TerrainSpec | None = None
    values: dict = field(default_factory=dict)  # ParameterSet entries ({} = nominal)
    nthread: int | None = 1

    def with_values(self, values: dict) -> ReplaySetup:
        return dataclasses.replace(self, values=dict(values))

    def sim(self, num_envs: int, step_hooks: Sequence[StepHook] = ()) -> Sim:
        sim = Sim(self.graph, num_envs, terrain=self.terrain, nthread=self.nthread, step_hooks=step_hooks)
        if self.values:
            sim.apply(ParameterSet.from_dict(self.values, name="replay"))
        return sim


def load_logs(paths: Sequence[str | Path], graph: BodyGraph, nthread: int | None = 1
              ) -> tuple[list[Episode], ReplaySetup]:
    """Every episode of the logs (of graph's robot) and the one setup they share."""
    paths = [paths] if isinstance(paths, (str, Path)) else list(paths)
    if not paths:
        raise UserError("logs=[]: give the target logs to read, e.g. logs=[target.mcap] (s2r rollout records them)")
    episodes, setups = [], set()
    for path in paths:
        contents = read_log(path, robot=graph.name)
        for ep, info in zip(contents.episodes, contents.info):
            rec = info.recording
            setups.add((rec.get("base", "standing"), repr(rec.get("terrain"))))
            episodes.append((ep, rec))
    if not episodes:
        raise UserError(f"logs {list(map(str, paths))}: no episodes")
    if len(setups) > 1:
        raise UserError(f"the logs mix setups (base, terrain) {sorted(setups)}; fit and evaluate one at a time")
    variant, spec = log_world(graph, episodes[0][1])
    return [e for e, _ in episodes], ReplaySetup(variant, spec, {}, nthread)


def identified_values(path: str | Path | None) -> dict:
    """{address: value or '*factor'} of the identified Params in an identified.yaml of `s2r sysid`."""
    if path is None:
        return {}
    path = Path(path)
    if not path.is_file():
        raise UserError(f"identified={path}: no such file; give the identified.yaml that s2r sysid wrote")
    doc = yaml.safe_load(path.read_text())
    if not isinstance(doc, dict) or not isinstance(doc.get("params"), dict):
        raise UserError(f"{path}: not an identified.yaml of s2r sysid (no 'params' mapping)")
    out = {}
    for address, p in doc["params"].items():
        if isinstance(p, dict) and p.get("identifiable", True) and "value" in p:
            out[address] = p["value"] if p.get("shared", "value") == "value" else f"*{float(p['value']):.6g}"
    if not out:
        log.warning("%s: no identified Params; the identified simulator is the nominal one", path)
    return out
