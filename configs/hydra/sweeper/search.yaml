# @package hydra
# An Optuna search (pip install -e .[optuna]) that scores each trial by one figure of its
# results.json (transfer/apps/sweep_objective.py): the search space is the command line's
# `key=interval(lo,hi)` / `choice(a,b)` overrides, the figure `callbacks.objective.key`.
#   s2r experiment hopper_dr -m hydra/sweeper=search hydra.callbacks.objective.key=wide_error_m \
#       'source.vz0_m_s.0=interval(1.5,4.5)' seeds=20
# Writes optimization_results.yaml (best_params, best_value) into the sweep dir beside one run
# dir per trial. Trials go through the launcher: hydra/launcher=local or ray with
# hydra.sweeper.n_jobs=2 runs two at a time. Maximize a speed: hydra.sweeper.direction=maximize.
# Resume a cut study: the same command with the same hydra.sweep.dir: the seeded sampler proposes
# the same trials, the finished ones are scored from their results.json, the rest run.
defaults:
  - optuna@sweeper
  - _self_

sweeper:
  direction: minimize
  n_trials: 20
  n_jobs: 1              # trials per batch handed to the launcher (TPE learns between batches)
  max_failure_rate: 0.0  # a failed trial (no results.json, no such key) stops the study
  sampler:
    seed: 0              # the same trials on every run of the same search
callbacks:
  objective:
    _target_: transfer.apps.sweep_objective.Objective
    key: ???             # a dotted path into results.json: wide_error_m, rows.0.speed_cm_s
hydra_logging:
  loggers:
    alembic: {level: WARNING}   # optuna's database layer announces its plugins at INFO
