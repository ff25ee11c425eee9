"""What `s2r experiment hopper_dr` prints and draws, from its results (see `transfer.apps.hopper_dr`).

    print_table(res, setup)        # both protocols over seeds, the single run beside them
    plot(head, res, setup, out)    # error_vs_horizon.png, trajectories.png, seeds.png

Every sentence printed about narrow against wide is computed from the paired tests in
`res`: "wide lower in more seeds" only when the two-sided sign test rejects an even split
at 5 %, "no difference detected" otherwise, and the p-values are printed beside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from transfer.apps.hopper_dr import ALPHA, CONTACT_MODELS, MODELS, DRSetup, SeedRun
from transfer.delta_models import rollout


def _ci(lo_hi) -> str:
    return f"[{lo_hi[0]:.4f}, {lo_hi[1]:.4f}]"


def _verdict(res: dict, prefix: str) -> str:
    """The sign test's reading at ALPHA, with both p-values; nothing the tests do not say."""
    k, n, ties = res[f"{prefix}wide_wins"], res[f"{prefix}pairs"], res[f"{prefix}ties"]
    p, w = res[f"{prefix}sign_test_p"], res[f"{prefix}wilcoxon_p"]
    tests = f"sign test p = {p:.3g}, Wilcoxon signed-rank p = {w:.3g}"
    if p >= ALPHA:
        return f"no difference detected at {ALPHA:.0%}: wide lower in {k} of {n} seeds ({tests})"
    lower = "wide" if k > n - ties - k else "narrow"
    return f"{lower} lower in more seeds than not, at {ALPHA:.0%} ({k} of {n} wide; {tests})"


def _comparison_rows(res: dict, prefix: str, label: str) -> None:
    share, (lo, hi) = res[f"{prefix}wide_wins_share"], res[f"{prefix}wide_wins_share_ci"]
    print(f"{label:34s} {res[f'{prefix}narrow_error_m']:8.4f} {_ci(res[f'{prefix}narrow_error_m_ci']):18s} "
          f"{res[f'{prefix}wide_error_m']:8.4f} {_ci(res[f'{prefix}wide_error_m_ci']):18s} "
          f"{res[f'{prefix}wide_minus_narrow_m']:+8.4f} {_ci(res[f'{prefix}wide_minus_narrow_m_ci']):18s} "
          f"{res[f'{prefix}wide_wins']:3d}/{res[f'{prefix}pairs']} = {100 * share:.0f}% "
          f"[{100 * lo:.0f}%, {100 * hi:.0f}%]")


def _header(first: str) -> None:
    print(f"{first:34s} {'narrow':>8s} {'95% CI':18s} {'wide':>8s} {'95% CI':18s} {'wide-narrow':>8s} "
          f"{'95% CI':18s} wide lower (95% CI)")


def print_table(res: dict, setup: DRSetup) -> None:
    k, one = res["seeds"], res["single_run"]
    span = f"seeds {res['seed']}..{res['seed'] + k - 1}"
    print(f"hopper DR over {k} seeds ({span}): {setup.narrow_traj} trajectories x {setup.steps} steps per "
          "source, a held-out random target terrain per seed; means over seeds, 95% bootstrap intervals, "
          "wide lower = share of seeds (Wilson interval)")
    print(f"\nheadline (the seed text's protocol): linear model [z, ż, 1], {setup.target_steps}-step open-loop "
          f"rollout from z0={setup.target_z0_m} m, vz0={setup.target_vz0_m_s} m/s "
          f"({100 * res['headline_stance_fraction']:.1f}% stance over the seeds' rollouts)")
    _header("mean |z error| [m]")
    pub_n, pub_w = res["published_narrow_error_m"], res["published_wide_error_m"]
    print(f"{'published (one seeded run)':34s} {pub_n:8.4f} {'':18s} {pub_w:8.4f} {'':18s} {pub_w - pub_n:+8.4f}")
    print(f"{'ours, seed ' + str(one['seed']) + ' (one run)':34s} {one['narrow_error_m']:8.4f} {'':18s} "
          f"{one['wide_error_m']:8.4f} {'':18s} {one['wide_error_m'] - one['narrow_error_m']:+8.4f}")
    _comparison_rows(res, "", f"ours, {k} seeds")
    print(f"persistence (hold z0), mean over seeds: {res['persistence_error_m']:.4f} m")
    print(f"=> {_verdict(res, '')}")

    windows = np.asarray(res["contact_windows_per_seed"])
    print(f"\ncontact protocol: {setup.contact_horizon}-step open-loop windows on the {setup.eval_traj} target "
          f"trajectories, every {setup.contact_stride}th start, only those holding a touchdown "
          f"({windows.mean():.0f} windows per seed, {100 * res['contact_stance_fraction']:.0f}% stance)")
    _header("mean |z error| [m]")
    print(f"{'ours, seed ' + str(one['seed']) + ' (one run)':34s} {one['contact_narrow_error_m']:8.4f} {'':18s} "
          f"{one['contact_wide_error_m']:8.4f} {'':18s} "
          f"{one['contact_wide_error_m'] - one['contact_narrow_error_m']:+8.4f}")
    _comparison_rows(res, "contact_", f"switched [z, ż, h, 1], {k} seeds")
    _comparison_rows(res["contact_linear"], "", f"linear [z, ż, 1], {k} seeds")
    print(f"persistence, mean over seeds: {res['contact_persistence_error_m']:.4f} m")
    print(f"=> switched model: {_verdict(res, 'contact_')}")
    print(f"=> linear model:   {_verdict(res['contact_linear'], '')}")

    print(f"\none-step error on the {setup.eval_traj} held-out target trajectories, seed {one['seed']} "
          f"({100 * one['stance_fraction']['eval']:.0f}% stance transitions); recursive = open loop")
    print(f"{'model':15s} {'|z| all [m]':>12s} {'stance':>9s} {'flight':>9s} {'|ż| all [m/s]':>14s} "
          f"{'stance':>9s} {'flight':>9s}  {f'recursive |z|, mean h=1..{setup.horizon} [m]':>30s}")
    for m in MODELS + CONTACT_MODELS:
        z, v = res["one_step_error_m"][m], res["one_step_velocity_error_m_s"][m]
        rec = res["recursive_error_m_mean_over_horizon"].get(m)
        print(f"{m:15s} {z['all']:12.3g} {z['stance']:9.3g} {z['flight']:9.3g} {v['all']:14.3g} "
              f"{v['stance']:9.3g} {v['flight']:9.3g}  {'-' if rec is None else f'{rec:.4f}':>30s}")
    print("(one-step |z| error is ~0 for the fitted models: Δz = dt·ż holds exactly in both modes; "
          "their error is all in ż, and compounds through z. The stance/flight split is the simulator's mode.)")


def plot(run: SeedRun, res: dict, setup: DRSetup, out: Path) -> None:
    from matplotlib.figure import Figure  # no pyplot: the caller's backend is left as it is

    colors = {"narrow": "tab:red", "wide": "tab:blue", "persistence": "tab:gray"}
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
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
    fig.suptitle(f"linear models: error against horizon on the held-out target terrain, seed {run.seed}")
    fig.tight_layout()
    fig.savefig(out / "error_vs_horizon.png", dpi=110)

    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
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

    fig = Figure(figsize=(10, 4.5))
    axes = fig.subplots(1, 2)
    for ax, prefix, title in zip(axes, ("", "contact_"), ("headline: linear model, a rollout almost all in flight",
                                                          "contact protocol: switched model")):
        a, b = np.asarray(res[f"{prefix}narrow_error_m_per_seed"]), np.asarray(res[f"{prefix}wide_error_m_per_seed"])
        ax.scatter(a, b, s=12, color="tab:purple", alpha=0.7)
        lim = [min(a.min(), b.min()), max(a.max(), b.max())]
        ax.plot(lim, lim, color="k", lw=0.8)
        ax.set(xlabel="narrow: mean |z error| [m]", ylabel="wide: mean |z error| [m]",
               title=f"{title}\nwide lower (below the line) in {res[f'{prefix}wide_wins']} of "
                     f"{res[f'{prefix}pairs']} seeds")
    fig.tight_layout()
    fig.savefig(out / "seeds.png", dpi=110)
