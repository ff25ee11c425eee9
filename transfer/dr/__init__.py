"""Domain randomization: terms that draw Params per environment, relative to nominal.

    dr = build_dr(cfg.dr, model)                 # configs/dr/*.yaml, named entries
    sim = Sim(graph, 512, reset_hooks=dr.reset_hooks(), step_hooks=dr.step_hooks())
    sim.reset(ids)                               # every term draws for ids, then set_const
    term = ParamTerm("actuator/.*/kp", 0.8, 1.2) # or build terms directly
    term.support(sim.nominal(term.param))        # absolute bounds per element

A term is a frozen dataclass and a reset hook `(sim, ids, rng) -> None` that writes
fresh draws through `Sim.write`, always from the nominal model, so resets never
compound; `Push` adds a step hook. Modules, one concept each:

- `distributions`: uniform / loguniform / truncnormal on [low, high], their CDFs, and a
  binned total-variation distance;
- `param_terms`: `ParamTerm`, any Param in scale / offset / absolute mode;
- `inertia`: `InertiaTerm`, mass and inertia scaled together (stays a valid body);
- `disturbances`: `ObservationNoise`, `Push`, `GravityTilt`;
- `perception`: `ScanNoise`, `MapOffset`, `ScanLatency`, `ScanDropout`: errors of the
  height scan a perceptive policy sees (`Perception` applies them in the env);
- `boards`: `TerrainTerm`, a board per environment, drawn when the Sim is built;
- `terrain_levels`: `TerrainLevels`, the anchors' per-environment terrain curriculum
  (rows of rising difficulty, promotion and demotion per episode), and its `LevelState`;
- `curriculum`: `Curriculum`, `CurriculumState`, `widen`;
- `build`: `build_dr` (config -> `DR`) and its one-line config errors.

`s2r dr show robot=littledog dr=wide` lists a config's terms with absolute bounds.
"""

from transfer.dr.boards import TerrainTerm
from transfer.dr.build import DR, build_dr
from transfer.dr.curriculum import Curriculum, CurriculumState, widen
from transfer.dr.disturbances import GravityTilt, ObservationNoise, Push
from transfer.dr.inertia import InertiaTerm
from transfer.dr.param_terms import ParamTerm
from transfer.dr.perception import MapOffset, Perception, ScanDropout, ScanLatency, ScanNoise
from transfer.dr.terrain_levels import LevelState, TerrainLevels

__all__ = [
    "DR",
    "Curriculum",
    "CurriculumState",
    "GravityTilt",
    "InertiaTerm",
    "LevelState",
    "MapOffset",
    "ObservationNoise",
    "ParamTerm",
    "Perception",
    "Push",
    "ScanDropout",
    "ScanLatency",
    "ScanNoise",
    "TerrainLevels",
    "TerrainTerm",
    "build_dr",
    "widen",
]
