"""The learner's update and returns run on their own torch threads while the physics is idle; collection keeps one."""

from __future__ import annotations

import torch


def test_the_update_runs_on_its_own_threads_and_collection_keeps_one():
    from types import SimpleNamespace

    from policies.training import update_threads

    seen = []
    runner = SimpleNamespace(alg=SimpleNamespace(update=lambda: seen.append(torch.get_num_threads()) or {"loss": 1.0},
                                                 compute_returns=lambda obs: seen.append(torch.get_num_threads())))
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        update_threads(runner, 2)
        runner.alg.compute_returns(None)  # the rollout's batched values are computed there
        assert runner.alg.update() == {"loss": 1.0}
        assert seen == [2, 2] and torch.get_num_threads() == 1
        plain = SimpleNamespace(alg=SimpleNamespace(update=runner.alg.update))
        update_threads(plain, None)  # None: the update keeps the collection's threads
        assert plain.alg.update is runner.alg.update
    finally:
        torch.set_num_threads(before)
