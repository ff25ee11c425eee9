"""Signed-derivative policy search: the update rule, a toy system, and the LittleDog app."""

import json
import subprocess
import sys

import numpy as np

from transfer.adapt.signed_derivative import SignedDerivative, search


def test_gradient_sums_the_signed_future_cost_gradients():
    rng = np.random.default_rng(0)
    T, k, n = 7, 3, 2
    phi, grad = rng.normal(size=(T, k)), rng.normal(size=(T, n))
    active = np.array([1, 1, 0, 1, 1, 1, 0], bool)
    sign = np.array([[1.0], [-1.0]])
    for horizon in (None, 2):
        want = np.zeros((k, 1))
        for t in np.flatnonzero(active):
            stop = T if horizon is None else min(T, t + horizon + 1)
            want += np.outer(phi[t], sum(grad[s] @ sign for s in range(t + 1, stop)))
        got = SignedDerivative(sign, 1.0, horizon).gradient(phi, grad, active)
        assert np.allclose(got, want / active.sum())


def test_search_learns_a_set_point_knowing_only_the_sign_of_the_gain():
    # s_{t+1} = 0.9 s_t + b u_t with b = 0.37 unknown to the learner, S = sign(b) = +1;
    # success when s stays within 0.05 of 1.0 over the second half of the trial
    def trial(theta):
        s, states, feats = 0.0, [], []
        for _ in range(40):
            phi = np.array([s, 1.0])
            s = 0.9 * s + 0.37 * float(phi @ theta[:, 0])
            feats.append(phi)
            states.append([s])
        states = np.array(states)
        grad = 2 * (states - 1.0)
        ok = bool(np.all(np.abs(states[20:, 0] - 1.0) < 0.05))
        return ok, np.array(feats), grad, np.ones(40, bool), float(((states - 1.0) ** 2).sum())

    log = search(trial, SignedDerivative(np.array([[1.0]]), 0.01), np.zeros((2, 1)), max_trials=200)
    assert log.first_success is not None and log.success_rate_after(20) >= 0.9
    assert log.cost[-1] < 0.5 * log.cost[0]


def test_the_app_writes_trials_to_first_success_and_the_next20_rate(tmp_path):
    res = subprocess.run([sys.executable, "-m", "transfer.cli", "adapt", "signed_derivative", "robot=littledog",
                          "target=littledog_payload", "max_trials=8", f"hydra.run.dir={tmp_path}"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    results = json.loads((tmp_path / "results.json").read_text())
    assert "trials_to_first_success" in results and "success_rate_next20" in results
    assert results["trials"][0]["success"] is False  # theta = 0: no shift, the robot tips
    assert "trials to first success" in res.stdout
