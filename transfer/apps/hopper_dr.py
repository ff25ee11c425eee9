"""`s2r experiment hopper_dr`: does a wider source (domain randomization) transfer better?

    s2r experiment hopper_dr                    # configs/hopper_dr.yaml: 200 seeds from seed 0
    s2r experiment hopper_dr seed=3 seeds=50
    s2r experiment hopper_dr source.wide_terrains=5 source.wide_traj_per_terrain=6

The seed's experiment (SEEDS.md, "Hybrid contact dynamics and the 1D hopper"). Two
sources of the same size: narrow = `narrow_traj` hopper trajectories on the nominal
terrain; wide = `wide_traj_per_terrain` trajectories on each of `wide_terrains` random
terrains; all `steps` transitions long, from z0, vz0 drawn uniformly. The target is a
held-out random terrain. Each seed draws all of this afresh, and every figure is a
statistic over seeds `seed` .. `seed + seeds − 1`; the run of seed `seed` is shown
beside it, since one seeded run settles nothing (the seed text's 0.3298 / 0.2982 m is one).

Two protocols, scored on the same seeds:
- headline (the seed text's): a linear delta model Δ[z, ż] = Θᵀ[z, ż, 1] fit on each
  source, a `target.steps`-step open-loop rollout from (z0, vz0) = (0.5 m, 4.5 m/s),
  mean |z error|. From that start the first touchdown comes at about 1 s, so a 500-step
  rollout is almost all flight: it measures how well each model learned free flight
  from data that mix flight with stance, not contact itself.
- contact: `hopper_contact.SwitchedDeltaModel` (an affine fit per side of the clearance
  z − h, with the terrain height h under the hopper as an input), scored by mean |z
  error| over `target.contact_horizon`-step open-loop windows on the `eval_traj` target
  trajectories (every `target.contact_stride`-th start) that contain a touchdown. The
  linear models and persistence are scored on the same windows for comparison.
For each, results.json holds the narrow and wide means over seeds with 95 % percentile
bootstrap intervals, the mean paired difference wide − narrow with its interval, the share
of seeds where wide is lower (strictly; Wilson interval), and the two-sided sign test and
Wilcoxon signed-rank test of the paired per-seed errors (`transfer.stats.compare_paired`;
its bootstrap draws from `np.random.default_rng(seed)`, so a run is reproducible). The
printed verdict is the sign test's at 5 %, nothing stronger. The diagnostics of the
single run (one-step error split by contact mode, recursive error against horizon,
persistence baseline) show where the models differ.

Seeding: `np.random.SeedSequence(seed).spawn(3)` gives three independent streams, in
this order: narrow starts; wide terrains then wide starts; target terrain then the starts
of its `eval_traj` diagnostic trajectories. So the target terrain is the first
`random_sine_params` draw of the third stream: in the wide source's distribution, but
not one of its terrains. Seeds are simulated `SEEDS_PER_BATCH` at a time in one
vectorized `simulate` call (each trajectory on its own terrain), which gives bit for bit
the numbers of one seed at a time.

Writes `results.json`, `error_vs_horizon.png`, `trajectories.png` and `seeds.png` (per-seed
errors, narrow against wide, both protocols) in the run directory.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from robots.errors import UserError
from transfer.apps.common import hydra_app
from transfer.apps.config_checks import Rule, check_value
from transfer.delta_models import LinearDeltaModel, Persistence, recursive_error, rollout
from transfer.hopper_contact import (
    IgnoresTerrain,
    SwitchedDeltaModel,
    TerrainModel,
    touchdown_windows,
    window_error,
)
from transfer.hopper_model import HopperParams, HopperRollout, simulate, sine_batch
from transfer.stats import compare_paired
from transfer.terrain import SineTerrain, random_sine_params, sine_terrain

log = logging.getLogger(__name__)
MODELS = ("narrow", "wide", "persistence")
"""The headline's models: linear fits on each source, and the hold-the-state baseline."""
CONTACT_MODELS = ("contact_narrow", "contact_wide")
"""`SwitchedDeltaModel` fits on each source."""
SEEDS_PER_BATCH = 16
"""Seeds simulated in one vectorized call: 16 x 70 trajectories x 1501 states take about 70 MB."""
ALPHA = 0.05


@dataclass(frozen=True)
class DRSetup:
    """Everything one seed of the experiment needs; `from_cfg` builds it from the config."""

    narrow_traj: int = 30
    wide_terrains: int = 10
    wide_traj_per_terrain: int = 3
    steps: int = 1500
    z0_m: tuple[float, float] = (0.3, 0.6)
    vz0_m_s: tuple[float, float] = (3.0, 5.5)
    nominal: SineTerrain = field(default_factory=SineTerrain)
    target_z0_m: float = 0.5
    target_vz0_m_s: float = 4.5
    target_steps: int = 500
    eval_traj: int = 10
    horizon: int = 500
    stride: int = 25
    contact_horizon: int = 500
    """Steps of each open-loop window of the contact protocol."""
    contact_stride: int = 25
    hopper: HopperParams = field(default_factory=HopperParams)

    @classmethod
    def from_cfg(cls, cfg: DictConfig) -> DRSetup:
        s, t = cfg.source, cfg.target
        setup = cls(
            narrow_traj=int(s.narrow_traj), wide_terrains=int(s.wide_terrains),
            wide_traj_per_terrain=int(s.wide_traj_per_terrain), steps=int(s.steps),
            z0_m=_range(s.z0_m, "source.z0_m"), vz0_m_s=_range(s.vz0_m_s, "source.vz0_m_s"),
            nominal=SineTerrain(**{k: float(v) for k, v in cfg.nominal.items()}),
            target_z0_m=float(t.z0_m), target_vz0_m_s=float(t.vz0_m_s), target_steps=int(t.steps),
            eval_traj=int(t.eval_traj), horizon=int(t.horizon), stride=int(t.stride),
            contact_horizon=int(t.contact_horizon), contact_stride=int(t.contact_stride),
            hopper=HopperParams(**{k: float(v) for k, v in cfg.hopper.items()}),
        )
        if setup.wide_terrains * setup.wide_traj_per_terrain != setup.narrow_traj:
            raise UserError(
                f"source.wide_terrains={setup.wide_terrains} x source.wide_traj_per_terrain="
                f"{setup.wide_traj_per_terrain} != source.narrow_traj={setup.narrow_traj}: the two "
                "sources must hold the same number of transitions")
        for name in ("narrow_traj", "steps", "target_steps", "eval_traj", "horizon", "stride",
                     "contact_horizon", "contact_stride"):
            if getattr(setup, name) < 1:
                raise UserError(f"{name}={getattr(setup, name)}: must be >= 1")
        for name in ("horizon", "contact_horizon"):
            if getattr(setup, name) >= setup.steps:
                raise UserError(f"target.{name}={getattr(setup, name)}: must be < source.steps={setup.steps}")
        return setup

    @property
    def rows(self) -> int:
        """Trajectories per seed: narrow, wide, eval, in that order."""
        return 2 * self.narrow_traj + self.eval_traj


def _range(value, name: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if lo > hi:
        raise UserError(f"{name}=[{lo}, {hi}]: low must be <= high")
    return lo, hi


@dataclass(frozen=True)
class SeedDraw:
    """One seed's random draws: the terrain of every trajectory, their starts, the target."""

    seed: int
    terrains: list[SineTerrain]
    """(rows,): narrow on the nominal terrain, then wide, then the eval trajectories on the target."""
    starts: np.ndarray
    """(2, rows): z0 [m] then vz0 [m/s]."""
    target: SineTerrain


def draw_seed(setup: DRSetup, seed: int) -> SeedDraw:
    rng_narrow, rng_wide, rng_target = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    n = setup.narrow_traj
    wide = [random_sine_params(rng_wide) for _ in range(setup.wide_terrains)]
    target = random_sine_params(rng_target)
    starts = [_starts(rng_narrow, n, setup), _starts(rng_wide, n, setup), _starts(rng_target, setup.eval_traj, setup)]
    terrains = [setup.nominal] * n + [t for t in wide for _ in range(setup.wide_traj_per_terrain)]
    return SeedDraw(seed=seed, terrains=terrains + [target] * setup.eval_traj,
                    starts=np.concatenate(starts, axis=1), target=target)


def _starts(rng: np.random.Generator, n: int, setup: DRSetup) -> np.ndarray:
    """(2, n): z0 then vz0, uniform; z0 drawn first for all n."""
    return np.stack([rng.uniform(*setup.z0_m, n), rng.uniform(*setup.vz0_m_s, n)])


@dataclass(frozen=True)
class SeedRun:
    """One seed's data, models and scores; heights in [m]."""

    seed: int
    target: SineTerrain
    truth: HopperRollout
    """(1, target_steps + 1): the headline target trajectory."""
    models: dict[str, LinearDeltaModel | Persistence]
    contact_models: dict[str, SwitchedDeltaModel]
    rollout_error_m: dict[str, float]
    """Mean |z error| of the headline open-loop rollout, per model of MODELS."""
    contact_error_m: dict[str, float]
    """Mean |z error| over the contact protocol's windows, per model of MODELS + CONTACT_MODELS."""
    contact_windows: int
    """Windows of the contact protocol (those holding a touchdown)."""
    one_step: dict[str, dict[str, np.ndarray]]
    """(2,): mean one-step |[z, ż] error| [m, m/s] on the eval trajectories: model -> {all, stance, flight}."""
    horizon_curve: dict[str, np.ndarray]
    """(horizon, 2): mean open-loop |[z, ż] error| [m, m/s] at horizons 1..horizon, per model of MODELS."""
    stance_fraction: dict[str, float]
    """Share of stance transitions: headline rollout, eval trajectories, contact windows."""


def run_seeds(setup: DRSetup, seeds: Sequence[int]) -> list[SeedRun]:
    """Simulate the seeds' sources and targets in one batch, then fit and score each seed."""
    draws = [draw_seed(setup, s) for s in seeds]
    terrains = [t for d in draws for t in d.terrains]
    z0, vz0 = np.concatenate([d.starts for d in draws], axis=1)
    data = simulate(sine_batch(terrains), z0, vz0, setup.steps, setup.hopper)
    ones = np.ones(len(draws))
    truth = simulate(sine_batch([d.target for d in draws]), setup.target_z0_m * ones, setup.target_vz0_m_s * ones,
                     setup.target_steps, setup.hopper)
    a1, a2, w1, w2 = (np.array([getattr(t, f) for t in terrains])[:, None] for f in ("a1", "a2", "w1", "w2"))
    heights = sine_terrain(data.x, a1, a2, w1, w2)  # type: ignore[arg-type]  # it broadcasts arrays
    rows = [slice(k * setup.rows, (k + 1) * setup.rows) for k in range(len(draws))]
    return [_score(setup, d, data.states[r], data.contact[r], heights[r], _row(truth, k))
            for k, (d, r) in enumerate(zip(draws, rows))]


def run_seed(setup: DRSetup, seed: int) -> SeedRun:
    """One seed on its own; the same numbers as in any batch of `run_seeds`."""
    return run_seeds(setup, [seed])[0]


def _row(roll: HopperRollout, k: int) -> HopperRollout:
    return HopperRollout(states=roll.states[k:k + 1], x=roll.x[k:k + 1], contact=roll.contact[k:k + 1],
                         contact_x=roll.contact_x[k:k + 1], params=roll.params)


def _score(setup: DRSetup, draw: SeedDraw, states: np.ndarray, contact: np.ndarray, heights: np.ndarray,
           truth: HopperRollout) -> SeedRun:
    """Fit both model classes on both sources; score them on the target."""
    n = setup.narrow_traj
    pick = {"narrow": slice(0, n), "wide": slice(n, 2 * n), "eval": slice(2 * n, None)}
    s, s_next, h = states[:, :-1], states[:, 1:], heights[:, :-1]
    flat = {name: (s[pick[name]].reshape(-1, 2), s_next[pick[name]].reshape(-1, 2), h[pick[name]].reshape(-1))
            for name in pick}
    models: dict[str, LinearDeltaModel | Persistence] = {
        name: LinearDeltaModel.fit(*flat[name][:2]) for name in ("narrow", "wide")}
    models["persistence"] = Persistence()
    try:
        contact_models = {f"contact_{name}": SwitchedDeltaModel.fit(*flat[name]) for name in ("narrow", "wide")}
    except ValueError as err:
        raise UserError(f"seed {draw.seed}: {err}; source.steps={setup.steps} may be too short to reach the "
                        "ground (the first touchdown comes after up to about 630 steps)") from err
    scored: dict[str, TerrainModel] = {**{m: IgnoresTerrain(models[m]) for m in MODELS}, **contact_models}
    es, es_next, eh = flat["eval"]
    stance = contact[pick["eval"]].reshape(-1)
    one_step = {name: {mode: _one_step(m, es, es_next, eh, mask)
                       for mode, mask in (("all", None), ("stance", stance), ("flight", ~stance))}
                for name, m in scored.items()}
    eval_states, eval_h, eval_c = states[pick["eval"]], heights[pick["eval"]], contact[pick["eval"]]
    curves = {name: recursive_error(models[name], eval_states, setup.horizon, setup.stride) for name in MODELS}
    chosen = touchdown_windows(eval_c, setup.contact_horizon, setup.contact_stride)
    contact_error = {name: window_error(m, eval_states, eval_h, chosen, setup.contact_horizon, setup.contact_stride)
                     for name, m in scored.items()}
    z_true = truth.states[0, 1:, 0]
    errors = {name: float(np.abs(rollout(models[name], truth.states[0, 0], setup.target_steps)[1:, 0] - z_true).mean())
              for name in MODELS}
    traj, start = np.nonzero(chosen)
    window_steps = (start * setup.contact_stride)[:, None] + np.arange(setup.contact_horizon)
    window_stance = float(eval_c[traj[:, None], window_steps].mean()) if traj.size else float("nan")
    return SeedRun(seed=draw.seed, target=draw.target, truth=truth, models=models, contact_models=contact_models,
                   rollout_error_m=errors, contact_error_m=contact_error, contact_windows=int(chosen.sum()),
                   one_step=one_step, horizon_curve=curves,
                   stance_fraction={"headline": float(truth.contact.mean()), "eval": float(stance.mean()),
                                    "contact_windows": window_stance})


def _one_step(model: TerrainModel, s: np.ndarray, s_next: np.ndarray, h: np.ndarray,
              mask: np.ndarray | None) -> np.ndarray:
    """(2,) mean |predict(s, h) − s_next| over the masked transitions; NaN where none."""
    err = np.abs(model.predict(s, h) - s_next)
    err = err if mask is None else err[mask]
    return err.mean(axis=0) if len(err) else np.full(2, np.nan)


def _paired(prefix: str, narrow: np.ndarray, wide: np.ndarray, rng: np.random.Generator) -> dict:
    """results.json keys of one narrow-vs-wide comparison over seeds; wide "wins" where strictly lower.

    `pairs` is the number of seeds compared: all of them, less any whose error is NaN (a
    seed whose eval trajectories hold no contact window).
    """
    c = compare_paired(narrow, wide, rng)
    return {f"{prefix}narrow_error_m": c.mean_a, f"{prefix}narrow_error_m_ci": c.mean_a_ci,
            f"{prefix}wide_error_m": c.mean_b, f"{prefix}wide_error_m_ci": c.mean_b_ci,
            f"{prefix}wide_minus_narrow_m": c.mean_diff, f"{prefix}wide_minus_narrow_m_ci": c.mean_diff_ci,
            f"{prefix}pairs": c.n, f"{prefix}wide_wins": c.b_lower, f"{prefix}ties": c.ties,
            f"{prefix}wide_wins_share": c.b_lower_share,
            f"{prefix}wide_wins_share_ci": c.b_lower_share_ci, f"{prefix}sign_test_p": c.sign_p,
            f"{prefix}wilcoxon_p": c.wilcoxon_p,
            f"{prefix}narrow_error_m_std": float(np.std(narrow)), f"{prefix}wide_error_m_std": float(np.std(wide)),
            f"{prefix}narrow_error_m_per_seed": narrow, f"{prefix}wide_error_m_per_seed": wide}


def summarize(runs: list[SeedRun], published: dict[str, float]) -> dict:
    """results.json: statistics over the seeds, then the first run (the configured seed) on its own."""
    head = runs[0]
    rng = np.random.default_rng(head.seed)

    def per_seed(field_: str, model: str) -> np.ndarray:
        return np.array([getattr(r, field_)[model] for r in runs])

    res = {"seed": head.seed, "seeds": len(runs), "seed_ids": [r.seed for r in runs]}
    res |= _paired("", per_seed("rollout_error_m", "narrow"), per_seed("rollout_error_m", "wide"), rng)
    res |= {"persistence_error_m": float(per_seed("rollout_error_m", "persistence").mean()),
            "published_narrow_error_m": published["narrow_error_m"],
            "published_wide_error_m": published["wide_error_m"],
            "headline_stance_fraction": float(np.mean([r.stance_fraction["headline"] for r in runs]))}
    res |= _paired("contact_", per_seed("contact_error_m", "contact_narrow"),
                   per_seed("contact_error_m", "contact_wide"), rng)
    linear = _paired("", per_seed("contact_error_m", "narrow"), per_seed("contact_error_m", "wide"), rng)
    res |= {"contact_linear": linear,
            "contact_persistence_error_m": float(per_seed("contact_error_m", "persistence").mean()),
            "contact_windows_per_seed": [r.contact_windows for r in runs],
            "contact_stance_fraction": float(np.nanmean([r.stance_fraction["contact_windows"] for r in runs]))}
    res["single_run"] = {
        "seed": head.seed, **{f"{m}_error_m": head.rollout_error_m[m] for m in MODELS},
        **{f"{m}_error_m": head.contact_error_m[m] for m in CONTACT_MODELS},
        **{f"contact_linear_{m}_error_m": head.contact_error_m[m] for m in MODELS},
        "contact_windows": head.contact_windows, "stance_fraction": head.stance_fraction,
        "target_terrain": vars(head.target)}
    res |= {
        "one_step_error_m": _per_mode(runs[:1], 0), "one_step_velocity_error_m_s": _per_mode(runs[:1], 1),
        "one_step_error_m_mean": _per_mode(runs, 0), "one_step_velocity_error_m_s_mean": _per_mode(runs, 1),
        "recursive_error_m_mean_over_horizon": {m: float(c[:, 0].mean()) for m, c in head.horizon_curve.items()},
        "recursive_error_m_at_horizon": {m: c[:, 0] for m, c in head.horizon_curve.items()},
        "theta": {m: model.theta for m, model in head.models.items() if isinstance(model, LinearDeltaModel)},
        "contact_theta": {m: {"flight": model.flight, "stance": model.stance}
                          for m, model in head.contact_models.items()},
    }
    return res


def _per_mode(runs: list[SeedRun], dim: int) -> dict[str, dict[str, float]]:
    """Model -> mode -> one-step error of state dimension dim, averaged over runs."""
    return {m: {k: float(np.mean([r.one_step[m][k][dim] for r in runs])) for k in ("all", "stance", "flight")}
            for m in MODELS + CONTACT_MODELS}


def run_experiment(setup: DRSetup, seed: int, seeds: int, published: dict[str, float]) -> tuple[dict, SeedRun]:
    """Seeds seed .. seed + seeds - 1, SEEDS_PER_BATCH at a time; returns (results, the configured seed's run)."""
    if seeds < 1:
        raise UserError(f"seeds={seeds}: must be >= 1")
    ids = list(range(seed, seed + seeds))
    runs = [r for k in range(0, seeds, SEEDS_PER_BATCH) for r in run_seeds(setup, ids[k:k + SEEDS_PER_BATCH])]
    return summarize(runs, published), runs[0]


@hydra_app("hopper_dr")
def main(cfg: DictConfig, out: Path) -> dict:
    from transfer.apps.hopper_dr_report import plot, print_table

    check_value("seeds", cfg.seeds, Rule("int", 1, 1_000_000))
    setup = DRSetup.from_cfg(cfg)
    log.info("hopper DR over %d seeds from seed %d", cfg.seeds, cfg.seed)
    published = {k: float(v) for k, v in cfg.published.items()}
    res, head = run_experiment(setup, int(cfg.seed), int(cfg.seeds), published)
    print_table(res, setup)
    plot(head, res, setup, out)
    return res
