"""Residual dynamics: learn f_target(s, a) = f_sim(s, a) + Δ(s, a) where no Param reaches.

    from transfer.residual.pipeline import FitSettings, fit_from_logs, evaluate_from_logs
    model, report = fit_from_logs(load_robot("littledog"), ["train.mcap"], FitSettings(kind="mlp"))
    model.save("residual.pt")
    results = evaluate_from_logs(graph, model, ["heldout.mcap"])    # one-step and 1 s open-loop errors
    sim = Sim(graph, 512, step_hooks=[residual_hook("residual.pt")])  # MuJoCo + gated Δ

Δ is a generalized force on the actuated joints, held for a control step and written to
`qfrc_applied` before it (what an unmodelled torque–speed curve or joint friction is).
The modules, in the order data flows:

- `data`: target logs → transitions (s_t, a_t, s_{t+1}), episode splits, the replay setup.
- `labels`: per transition, the torque that makes the simulator reproduce s_{t+1}
  (finite-difference Jacobian, one Gauss–Newton step and a chord step, all in one Batch).
- `features`: per-joint features (q, q̇, ctrl − q, normalized servo demand and speed, the
  joint's axis and place in the body) and base features; `JointLayout` for any robot.
- `nets`: `JointMLPEnsemble` (all joints at once) and `BodyGraphEnsemble` (one module
  shared by every joint: runs on any joint count).
- `gate`: Mahalanobis distance and ensemble spread, thresholds on validation, a smooth
  fall-off to exactly 0: off its data the residual is physics.
- `model`: `ResidualModel` (standardize, ensemble, gate, scale; save/load with
  `weights_only=True`); `fit`: training and gate calibration.
- `hook`: `ResidualHook`, the Sim step hook of the augmented simulator
  (`s2r train residual=PATH`: `LocomotionEnv(step_hooks=(residual_hook(PATH),))`).
- `replay`, `diagnostics`, `plots`: one-step and open-loop errors for nominal,
  identified, residual and persistence, by contact mode, joint and body.
- `pipeline`: what `s2r residual fit` / `s2r residual eval` run; `demo`: the numbers for
  `make demo` in under two minutes; `cross_robot`: the LittleDog-trained body-graph
  model on Solo-8 (8 joints) against models fitted on Solo-8 itself.

Importing this package imports nothing; torch loads with `model`.
"""
