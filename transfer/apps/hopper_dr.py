"""`s2r experiment hopper_dr`: does a wider source (domain randomization) transfer better?

    s2r experiment hopper_dr                    # configs/hopper_dr.yaml: 20 seeds, seed 0 headline
    s2r experiment hopper_dr seed=3 num_seeds=50
    s2r experiment hopper_dr source.wide_terrains=5 source.wide_traj_per_terrain=6

The seed's experiment (SEEDS.md, "Hybrid contact dynamics and the 1D hopper"). Two
sources of the same size: narrow = `narrow_traj` hopper trajectories on the nominal
terrain; wide = `wide_traj_per_terrain` trajectories on each of `wide_terrains` random
terrains; all `steps` transitions long, from z0, vz0 drawn uniformly. A linear delta model
Δ[z, ż] = Θᵀ[z, ż, 1] is fit on each. The target is a held-out random terrain; the
headline is the mean |z error| of a `target.steps`-step open-loop rollout from
(z0, vz0) = (0.5 m, 4.5 m/s), printed beside the seed's published 0.3298 / 0.2982 m.

Seeding: `np.random.SeedSequence(seed).spawn(3)` gives three independent streams, in
this order: narrow starts; wide terrains then wide starts; target terrain then the starts
of its `eval_traj` diagnostic trajectories. So the target terrain is the first
`random_sine_params` draw of the third stream: in the wide source's distribution, but
not one of its terrains. Seed `seed` is the headline; seeds seed .. seed + num_seeds − 1
are averaged, and the share of seeds where wide beats narrow is reported, since one seed
settles nothing. Note that from (0.5 m, 4.5 m/s) the first touchdown comes at about 1 s,
so a 500-step rollout is nearly all flight: the headline measures how well each model
learned free flight from data that mixes flight with stance, not contact itself. The
diagnostics on the eval trajectories (one-step error split by contact mode, recursive
error against horizon, persistence baseline) are there to show the contact part.

Writes `results.json`, `error_vs_horizon.png` and `trajectories.png` in the run directory.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from robots.errors import UserError
from transfer.apps.common import hydra_app
from transfer.delta_models import LinearDeltaModel, Persistence, one_step_error, recursive_error, rollout
from transfer.hopper_model import HopperParams, HopperRollout, simulate, sine_batch
from transfer.terrain import SineTerrain, random_sine_params

log = logging.getLogger(__name__)
MODELS = ("narrow", "wide", "persistence")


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
            hopper=HopperParams(**{k: float(v) for k, v in cfg.hopper.items()}),
        )
        if setup.wide_terrains * setup.wide_traj_per_terrain != setup.narrow_traj:
            raise UserError(
                f"source.wide_terrains={setup.wide_terrains} x source.wide_traj_per_terrain="
                f"{setup.wide_traj_per_terrain} != source.narrow_traj={setup.narrow_traj}: the two "
                "sources must hold the same number of transitions")
        for name in ("narrow_traj", "steps", "target_steps", "eval_traj", "horizon", "stride"):
            if getattr(setup, name) < 1:
                raise UserError(f"{name}={getattr(setup, name)}: must be >= 1")
        if setup.horizon >= setup.steps:
            raise UserError(f"target.horizon={setup.horizon}: must be < source.steps={setup.steps}")
        return setup


def _range(value, name: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if lo > hi:
        raise UserError(f"{name}=[{lo}, {hi}]: low must be <= high")
    return lo, hi


@dataclass(frozen=True)
class SeedRun:
    """One seed's data, models and scores; heights in [m]."""

    seed: int
    target: SineTerrain
    truth: HopperRollout
    """(1, target_steps + 1): the headline target trajectory."""
    models: dict[str, LinearDeltaModel | Persistence]
    rollout_error_m: dict[str, float]
    """Mean |z error| of the headline open-loop rollout, per model."""
    one_step: dict[str, dict[str, np.ndarray]]
    """(2,): mean one-step |[z, ż] error| [m, m/s] on the eval trajectories: model -> {all, stance, flight}."""
    horizon_curve: dict[str, np.ndarray]
    """(horizon, 2): mean open-loop |[z, ż] error| [m, m/s] at horizons 1..horizon, per model."""
    stance_fraction: dict[str, float]
    """Share of stance transitions: headline rollout, eval trajectories."""


def run_seed(setup: DRSetup, seed: int) -> SeedRun:
    """Simulate both sources and the target, fit both models, score them."""
    rng_narrow, rng_wide, rng_target = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    n, p = setup.narrow_traj, setup.hopper
    wide = [random_sine_params(rng_wide) for _ in range(setup.wide_terrains)]
    target = random_sine_params(rng_target)
    starts = [_starts(rng_narrow, n, setup), _starts(rng_wide, n, setup), _starts(rng_target, setup.eval_traj, setup)]
    terrains = [setup.nominal] * n + [t for t in wide for _ in range(setup.wide_traj_per_terrain)]
    terrains += [target] * setup.eval_traj
    z0, vz0 = np.concatenate(starts, axis=1)
    data = simulate(sine_batch(terrains), z0, vz0, setup.steps, p)
    truth = simulate(target, setup.target_z0_m, setup.target_vz0_m_s, setup.target_steps, p)
    s, s_next, contact = (a.reshape(len(terrains), setup.steps, -1) for a in data.transitions())
    pick = {"narrow": slice(0, n), "wide": slice(n, 2 * n), "eval": slice(2 * n, None)}
    models = {name: LinearDeltaModel.fit(s[pick[name]].reshape(-1, 2), s_next[pick[name]].reshape(-1, 2))
              for name in ("narrow", "wide")} | {"persistence": Persistence()}
    es, es_next = s[pick["eval"]].reshape(-1, 2), s_next[pick["eval"]].reshape(-1, 2)
    stance = contact[pick["eval"]].reshape(-1)
    one_step = {name: {mode: one_step_error(m, es, es_next, mask)
                       for mode, mask in (("all", None), ("stance", stance), ("flight", ~stance))}
                for name, m in models.items()}
    curves = {name: recursive_error(m, data.states[pick["eval"]], setup.horizon, setup.stride)
              for name, m in models.items()}
    z_true = truth.states[0, 1:, 0]
    errors = {name: float(np.abs(rollout(m, truth.states[0, 0], setup.target_steps)[1:, 0] - z_true).mean())
              for name, m in models.items()}
    return SeedRun(seed=seed, target=target, truth=truth, models=models, rollout_error_m=errors,
                   one_step=one_step, horizon_curve=curves,
                   stance_fraction={"headline": float(truth.contact.mean()), "eval": float(stance.mean())})


def _starts(rng: np.random.Generator, n: int, setup: DRSetup) -> np.ndarray:
    """(2, n): z0 then vz0, uniform; z0 drawn first for all n."""
    return np.stack([rng.uniform(*setup.z0_m, n), rng.uniform(*setup.vz0_m_s, n)])


def summarize(runs: list[SeedRun], published: dict[str, float]) -> dict:
    """results.json: the headline (first run), per-seed arrays and across-seed statistics."""
    head = runs[0]
    narrow = np.array([r.rollout_error_m["narrow"] for r in runs])
    wide = np.array([r.rollout_error_m["wide"] for r in runs])
    return {
        "seed": head.seed, "seeds": [r.seed for r in runs],
        "narrow_error_m": head.rollout_error_m["narrow"], "wide_error_m": head.rollout_error_m["wide"],
        "persistence_error_m": head.rollout_error_m["persistence"],
        "published_narrow_error_m": published["narrow_error_m"],
        "published_wide_error_m": published["wide_error_m"],
        "narrow_error_m_per_seed": narrow, "wide_error_m_per_seed": wide,
        "narrow_error_m_mean": narrow.mean(), "narrow_error_m_std": narrow.std(),
        "wide_error_m_mean": wide.mean(), "wide_error_m_std": wide.std(),
        "fraction_wide_better": float(np.mean(wide < narrow)),
        "one_step_error_m": _per_mode(runs[:1], 0), "one_step_velocity_error_m_s": _per_mode(runs[:1], 1),
        "one_step_error_m_mean": _per_mode(runs, 0), "one_step_velocity_error_m_s_mean": _per_mode(runs, 1),
        "recursive_error_m_mean_over_horizon": {m: float(c[:, 0].mean()) for m, c in head.horizon_curve.items()},
        "recursive_error_m_at_horizon": {m: c[:, 0] for m, c in head.horizon_curve.items()},
        "stance_fraction": head.stance_fraction,
        "target_terrain": vars(head.target),
        "theta": {m: model.theta for m, model in head.models.items() if isinstance(model, LinearDeltaModel)},
    }


def _per_mode(runs: list[SeedRun], dim: int) -> dict[str, dict[str, float]]:
    """Model -> mode -> one-step error of state dimension dim, averaged over runs."""
    return {m: {k: float(np.mean([r.one_step[m][k][dim] for r in runs])) for k in ("all", "stance", "flight")}
            for m in MODELS}


def print_table(res: dict, setup: DRSetup) -> None:
    k = len(res["seeds"])
    print(f"hopper DR: {setup.narrow_traj} trajectories x {setup.steps} steps per source; "
          f"{setup.target_steps}-step open-loop rollout from z0={setup.target_z0_m} m, "
          f"vz0={setup.target_vz0_m_s} m/s on a held-out terrain "
          f"(seed {res['seed']}: {', '.join(f'{a}={v:.3f}' for a, v in res['target_terrain'].items())}; "
          f"{100 * res['stance_fraction']['headline']:.0f}% stance)")
    print(f"{'mean |z error| [m]':34s} {'narrow':>8s} {'wide':>8s}  wide < narrow")
    pub_n, pub_w = res["published_narrow_error_m"], res["published_wide_error_m"]
    print(f"{'published (one seeded run)':34s} {pub_n:8.4f} {pub_w:8.4f}  {'yes' if pub_w < pub_n else 'no'}")
    n0, w0 = res["narrow_error_m"], res["wide_error_m"]
    print(f"{'ours, seed ' + str(res['seed']):34s} {n0:8.4f} {w0:8.4f}  {'yes' if w0 < n0 else 'no'}")
    print(f"{f'ours, mean over {k} seeds':34s} {res['narrow_error_m_mean']:8.4f} {res['wide_error_m_mean']:8.4f}"
          f"  {round(res['fraction_wide_better'] * k)}/{k} seeds")
    print(f"{'  (std across seeds)':34s} {res['narrow_error_m_std']:8.4f} {res['wide_error_m_std']:8.4f}")
    print(f"persistence (hold z0), seed {res['seed']}: {res['persistence_error_m']:.4f} m")
    print(f"\none-step error on {setup.eval_traj} held-out target trajectories, seed {res['seed']} "
          f"({100 * res['stance_fraction']['eval']:.0f}% stance transitions); recursive = open loop")
    print(f"{'model':12s} {'|z| all [m]':>12s} {'stance':>9s} {'flight':>9s} {'|ż| all [m/s]':>14s} "
          f"{'stance':>9s} {'flight':>9s}  {f'recursive |z|, mean h=1..{setup.horizon} [m]':>30s}")
    for m in MODELS:
        z, v = res["one_step_error_m"][m], res["one_step_velocity_error_m_s"][m]
        print(f"{m:12s} {z['all']:12.3g} {z['stance']:9.3g} {z['flight']:9.3g} {v['all']:14.3g} "
              f"{v['stance']:9.3g} {v['flight']:9.3g}  {res['recursive_error_m_mean_over_horizon'][m]:30.4f}")
    print("(a linear model's one-step |z| error is ~0: Δz = dt·ż holds exactly in both modes; "
          "the model's error is all in ż, and compounds through z)")


def plot(run: SeedRun, setup: DRSetup, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"narrow": "tab:red", "wide": "tab:blue", "persistence": "tab:gray"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    h = np.arange(1, setup.horizon + 1)
    for d, (ax, unit) in enumerate(zip(axes, ("|z error| [m]", "|ż error| [m/s]"))):
        for m, c in colors.items():
            ax.plot(h, run.horizon_curve[m][:, d], color=c, label=f"{m}: recursive (open loop)")
            one = run.one_step[m]["all"][d]
            if one > 1e-9:  # the linear models' one-step |z| is round-off (Δz = dt·ż is exact)
                ax.axhline(one, color=c, ls="--", lw=0.9, label=f"{m}: one-step {one:.2g}")
        ax.set(xscale="log", yscale="log", xlabel="horizon [steps of 2 ms]", ylabel=f"mean {unit}")
        ax.set_ylim(bottom=1e-7)
        if d == 0:
            ax.text(0.02, 0.97, "linear models' one-step |z|: round-off (off scale)", transform=ax.transAxes,
                    fontsize=7, va="top")
        ax.legend(fontsize=7)
    fig.suptitle(f"error against horizon on the held-out target terrain, seed {run.seed}")
    fig.tight_layout()
    fig.savefig(out / "error_vs_horizon.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4))
    x, z = run.truth.x[0], run.truth.states[0, :, 0]
    ax.fill_between(x, run.target(x), run.target(x).min() - 0.1, color="peru", alpha=0.4, label="target terrain")
    ax.plot(x, z, color="k", lw=2, label="true")
    for m in ("narrow", "wide"):
        pred = rollout(run.models[m], run.truth.states[0, 0], setup.target_steps)[:, 0]
        ax.plot(x, pred, color=colors[m], ls="--", label=f"{m}: {run.rollout_error_m[m]:.3f} m")
    ax.set(xlabel="x [m]", ylabel="z [m]", title=f"{setup.target_steps}-step open-loop rollouts, seed {run.seed}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "trajectories.png", dpi=110)
    plt.close(fig)


def run_experiment(setup: DRSetup, seed: int, num_seeds: int,
                   published: dict[str, float]) -> tuple[dict, SeedRun]:
    """Seeds seed .. seed + num_seeds - 1; returns (results, the headline run)."""
    if num_seeds < 1:
        raise UserError(f"num_seeds={num_seeds}: must be >= 1")
    runs = [run_seed(setup, seed + i) for i in range(num_seeds)]
    return summarize(runs, published), runs[0]


@hydra_app("hopper_dr")
def main(cfg: DictConfig, out: Path) -> dict:
    setup = DRSetup.from_cfg(cfg)
    log.info("hopper DR over %d seeds from seed %d", cfg.num_seeds, cfg.seed)
    published = {k: float(v) for k, v in cfg.published.items()}
    res, head = run_experiment(setup, int(cfg.seed), int(cfg.num_seeds), published)
    print_table(res, setup)
    plot(head, setup, out)
    return res
