"""System identification: Params estimated from logs, with 95 % intervals and flags.

    problem = build_problem(graph, episodes, ["joint/.*/damping", "actuator/.*/kp",
                            "actuator/.*/delay", "body/trunk/mass"], window_s=0.5)
    estimate = fit_trajectory(problem, np.random.default_rng(0))     # or estimate_delay, fit_regressor
    estimate.params["body/trunk/mass"].value, .ci, .identifiable
    estimate.to_yaml("identified.yaml"); estimate.to_dr()           # dr=from_sysid sysid_result=...

`s2r sysid` (transfer/apps/sysid_app.py) runs this on MCAP logs of `s2r rollout`.
Modules, one concept each:

- `problem`: `SysidProblem`, `build_problem` (every input check: robot, signals, Params);
- `data`: logs against the model (world or hung rig), windows, initial states with the
  control history rebuilt; `params`: one address as one number (`FitParam`), priors;
- `methods/replay`: window replays as a mujoco.sysid residual (ModelSequences,
  build_model through `robots.params`, modify_residual, a persistent rollout pool);
- `methods/shooting`: window initial states as nuisance unknowns (marginalized);
- `methods/trajectory`: trajectory matching on mujoco.sysid's optimize (LM);
- `methods/delay`: actuator delays over whole physics steps;
- `methods/regressor`: Pinocchio joint-torque regressor, base parameters, consistency;
- `identifiability`: intervals (mujoco.sysid's, clustered by window) and flags;
- `estimate`: `Estimate`, identified.yaml, `to_dr`; `dr_term`: `dr=from_sysid`;
- `record`: Episodes recorded from a Sim in memory (tests, examples);
- `backend`: the optional engines (the `mujoco[sysid]` extra, Pinocchio); `report`:
  mujoco.sysid's HTML report on a few windows.

A sysid method is a function `(problem, rng, ...) -> Estimate`.
"""
