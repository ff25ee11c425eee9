"""When the trajectory fit stops working: the stalled Levenberg-Marquardt rule, the
narrowed delay search, and the rollouts each phase reports."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from test_sysid_support import record_arm, sensor_noise, write_arm

from robots.graph import load_robot
from sysid.backend import mujoco_sysid
from sysid.methods import delay, trajectory
from sysid.methods.batch import rolled_out
from sysid.problem import build_problem


class Rosenbrock:
    """The Replay interface `_least_squares` uses, on r = (1 - a, 10 (b - a^2)): a curved
    valley that Levenberg-Marquardt walks down in many steps of falling gain."""

    def __init__(self) -> None:
        self.mjs = mujoco_sysid()
        self.problem = SimpleNamespace(param=lambda address: SimpleNamespace(scale=1.0))

    def parameters(self, numbers, free):
        pdict = self.mjs.ParameterDict()
        for a in ("a", "b"):
            pdict.add(self.mjs.Parameter(a, nominal=numbers[a], min_value=-5.0, max_value=5.0, frozen=a not in free))
        return pdict

    def numbers(self, pdict):
        return {a: float(pdict[a].value[0]) for a in ("a", "b")}

    def residual_fn(self, x, pdict, **_):
        cols = np.asarray(x, float).reshape(2, -1)
        r = np.stack([1.0 - cols[0], 10.0 * (cols[1] - cols[0] ** 2)])
        return ([r[:, 0]] if np.ndim(x) == 1 else [r]), [], []

    def jacobian(self, pdict, x):
        a = float(np.asarray(x).reshape(-1)[0])
        return np.array([[-1.0, 0.0], [-20.0 * a, 10.0]])


def test_the_stall_rule_raises_only_for_a_small_accepted_step():
    small = SimpleNamespace(reduction=trajectory.STALL / 4)  # |r|^2 / 2 lowered by STALL / 4
    with pytest.raises(trajectory._Stalled) as stop:
        trajectory._stop_when_stalled([small])
    assert stop.value.entry is small
    trajectory._stop_when_stalled([SimpleNamespace(reduction=trajectory.STALL)])  # big enough
    trajectory._stop_when_stalled([SimpleNamespace(reduction=0.0)])  # the log of the end point


def test_a_stalled_fit_ends_at_the_point_before_its_small_step(monkeypatch):
    start = {"a": -1.2, "b": 1.0}
    monkeypatch.setattr(trajectory, "STALL", 0.0)  # never stalls: to convergence
    full, full_iters, _ = trajectory._least_squares(Rosenbrock(), start, ["a", "b"], max_iters=100)
    assert full == pytest.approx({"a": 1.0, "b": 1.0}, abs=1e-4)
    # a threshold above every step's gain stops at the first step, where the fit began
    monkeypatch.setattr(trajectory, "STALL", 1e9)
    first, iters, half = trajectory._least_squares(Rosenbrock(), start, ["a", "b"], max_iters=100)
    assert first == pytest.approx(start) and iters == 1 < full_iters
    assert set(half) == {"a", "b"} and all(h > 0 for h in half.values())  # from the Jacobian there
    # a threshold in between stops on the way, lower than it began and short of convergence
    monkeypatch.setattr(trajectory, "STALL", 0.1)
    mid, mid_iters, _ = trajectory._least_squares(Rosenbrock(), start, ["a", "b"], max_iters=100)

    def cost(p):
        return (1 - p["a"]) ** 2 + 100 * (p["b"] - p["a"] ** 2) ** 2

    assert cost(full) < cost(mid) < cost(start) and 1 < mid_iters < full_iters


def test_phases_report_their_rollouts_and_a_held_delay_searches_one_step(tmp_path, monkeypatch):
    arm = load_robot(write_arm(tmp_path))
    ep = record_arm(arm, {"actuator/.*/kp": 17.0, "actuator/.*/delay": 0.012}, 2.0, sensor_noise(1e-3, 2e-2))
    problem = build_problem(arm, [ep], ["actuator/.*/kp", "actuator/.*/delay"], window_s=0.5)
    searched = []
    search = delay.search

    def recording(replay, numbers, smooth, around=None):
        searched.append(around)
        return search(replay, numbers, smooth, around)

    monkeypatch.setattr(delay, "search", recording)
    monkeypatch.setattr(trajectory, "CONVERGED", 0.0)  # every round runs: rounds 1-3, then the intervals
    before = rolled_out()
    est = trajectory.fit_trajectory(problem, np.random.default_rng(0), nthread=1, rounds=4)
    held = [r["numbers"]["actuator/.*/delay"] for r in est.report["rounds"]]
    # a round after one that left the delay where it was searches one step either side; the
    # first and the final search (the delay's interval) go the whole way
    expect = [trajectory.SEARCH_STEPS] + [trajectory.HELD_STEPS if a == b else trajectory.SEARCH_STEPS
                                          for a, b in zip(held[:-2], held[1:-1])] + [trajectory.SEARCH_STEPS]
    assert searched == expect and trajectory.HELD_STEPS in searched
    rollouts, seconds = est.report["rollouts"], est.report["seconds"]
    assert list(rollouts) == list(seconds)
    # (later phases may roll out nothing: columns seen since the states last moved come from the cache)
    assert all(rollouts[f"round 1 {phase}"] > 0 for phase in ("states", "delays", "fit")), str(rollouts)
    assert sum(rollouts.values()) == rolled_out() - before
    assert est.params["actuator/.*/delay"].value == pytest.approx(0.012)
