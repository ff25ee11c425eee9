"""One override grammar: `set={addr: value}` in every app that builds a simulation, typed configs.

Each app runs in this process (`transfer.cli.main`, as `s2r` runs it) at its smallest:
one or two environments, a fraction of a second of simulation. `set=` must be accepted
and must reach the simulator: a value read back from it (`results.json: set`, a log's
metadata), or physics that only the set values explain (ten times gravity topples the
robot; replaying a log under the Params it was recorded with leaves nothing to explain).
The tiny target's member sets gravity itself, so `set=` winning over a member is tested too.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from transfer.apps.config_checks import check_value, rules_of
from transfer.cli import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TINY_TARGET = """name: tiny
robot: littledog
duration_s: 0.4
perturbation: {xy_m: 0.0, yaw_rad: 0.0, joint_rad: 0.0}
members:
  flat: {set: {option/gravity: [0, 0, -9.81]}}
"""
HEAVY = "set={option/gravity:[0,0,-100]}"  # ten times gravity: LittleDog's servos cannot hold it up
DAMPED = "set={joint/.*/damping:0.035,body/trunk/mass:'*1.5'}"  # nominal: 0.01 N·m·s/rad, 2 kg
TRAIN = ["num_envs=2", "policy.num_steps_per_env=4", "max_iterations=1", "eval_every=1", "eval_episodes=1",
         "eval_duration_s=0.4", "nthread=1", "torch_threads=1", "policy.actor.hidden_dims=[8]",
         "policy.critic.hidden_dims=[8]"]
SIM_APPS = ["run", "eval", "rollout", "train", "bench_train", "sysid", "residual_fit", "residual_eval",
            "adapt_eval", "adapt_signed_derivative", "bench_sim", "demo"]


@pytest.fixture(scope="module")
def configs(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("configs")
    (root / "target").mkdir()
    (root / "target" / "tiny.yaml").write_text(TINY_TARGET)
    return root


@pytest.fixture(autouse=True)
def _env(monkeypatch, tmp_path):
    monkeypatch.setenv("S2R_ROBOTS", str(tmp_path / "user_robots"))
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")  # what `s2r` sets; restored after each test


def s2r(configs: Path, out: Path, *args: str) -> dict:
    """`s2r args` into out, the tiny target on the search path; its results.json."""
    main([*args, f"hydra.run.dir={out}", f"hydra.searchpath=[file://{configs}]"])
    return json.loads((out / "results.json").read_text())


@pytest.fixture(scope="module")
def log(configs, tmp_path_factory) -> tuple[Path, dict]:
    """Two episodes of LittleDog standing under DAMPED, on the flat floor; and the rollout's results."""
    out = tmp_path_factory.mktemp("rollout")
    res = s2r(configs, out, "rollout", "target=tiny", "controller=stand", "floor=flat", "episodes=2", "duration_s=1.2",
              "nthread=1", DAMPED)
    return Path(res["out"]), res


@pytest.fixture(scope="module")
def rma_run(configs, tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("rma")
    res = s2r(configs, out, "train", *TRAIN, "adapt=rma", "adapt.history_len=4", "adapt.student.iterations=1",
              "adapt.student.eval_every=1", "adapt.student.model.conv=[[4,2,1]]", "adapt.student.model.embed_dims=[8]",
              HEAVY)
    return out, res


def test_every_key_of_every_app_has_a_type_its_default_satisfies_and_every_simulation_app_has_set():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(str(CONFIGS), version_base=None):
        for app in sorted(p.stem for p in CONFIGS.glob("*.yaml")):
            cfg, rules = compose(app), rules_of(app)
            untyped = [k for k in cfg if k not in rules]
            assert not untyped, f"{app}: no type for {untyped} in transfer/apps/config_checks.py"
            for key in cfg:
                if not (OmegaConf.is_missing(cfg, key) or OmegaConf.is_interpolation(cfg, key)):
                    check_value(f"{app}: {key}", cfg[key], rules[key])
            if app in SIM_APPS:
                assert "set" in cfg and cfg.set is None, app


def test_run(configs, tmp_path):
    res = s2r(configs, tmp_path, "run", "robot=hopper", "controller=hop", "duration_s=0.2", "video=false",
              "set={body/body/mass:1.7}")
    assert res["set"] == {"body/body/mass": [[1.7]]}


def test_eval_set_wins_over_the_member(configs, tmp_path):
    plain = s2r(configs, tmp_path / "plain", "eval", "target=tiny", "episodes=1", "nthread=1")
    heavy = s2r(configs, tmp_path / "heavy", "eval", "target=tiny", "episodes=1", "nthread=1", HEAVY)
    assert [r["fell"] for r in _episodes(tmp_path / "plain")] == [False]
    assert [r["fell"] for r in _episodes(tmp_path / "heavy")] == [True]
    assert heavy["set"] == {"option/gravity": [0, 0, -100]} and plain["set"] == {}


def test_rollout_logs_the_set_values_read_back(log):
    from transfer.logs import read_log

    path, res = log
    assert res["episodes"] == 2
    for ep in read_log(path).episodes:
        params = ep.meta.params
        assert params["joint/.*/damping"] == pytest.approx([0.035] * 12)
        assert params["body/trunk/mass"] == pytest.approx([3.0])
        assert params["option/gravity"] == pytest.approx([0, 0, -9.81])  # the member's own, untouched


def test_sysid_replays_in_the_set_model(log, configs, tmp_path):
    res = s2r(configs, tmp_path, "sysid", f"logs=[{log[0]}]", "params=[joint/.*/damping]", "window_s=0.1",
              "max_windows=2", "rounds=1", "max_iters=1", "report=false", "nthread=1", "set={body/trunk/mass:3.0}")
    assert res["set"] == {"body/trunk/mass": [[3.0]]}


def test_residual_fit_against_the_set_simulator(log, configs, tmp_path):
    """Labels are the torques the simulator lacks: none left when it has the log's own Params."""
    fit = ["residual", "fit", f"logs=[{log[0]}]", "net.members=1", "net.hidden=[8]", "train.steps=2",
           "train.eval_every=1", "label.newton=1", "label.refine=0", "val_fraction=0.5"]
    plain = s2r(configs, tmp_path / "plain", *fit)
    matched = s2r(configs, tmp_path / "matched", *fit, DAMPED)
    assert matched["against"] == "nominal + set" and matched["base_values"] == {
        "joint/.*/damping": 0.035, "body/trunk/mass": "*1.5"}
    assert matched["labels"]["mean_abs_nm"] < 0.1 * plain["labels"]["mean_abs_nm"]


def test_residual_eval_on_the_set_simulator(log, configs, tmp_path):
    ev = ["residual", "eval", f"logs=[{log[0]}]", "plots=false", "stride_s=0.1"]
    plain = s2r(configs, tmp_path / "plain", *ev)
    matched = s2r(configs, tmp_path / "matched", *ev, DAMPED)
    assert matched["one_step_error"]["nominal"] < 0.1 * plain["one_step_error"]["nominal"]


def test_train_pins_set_over_the_dr_and_in_the_nominal_checks(configs, tmp_path):
    res = s2r(configs, tmp_path, "train", *TRAIN, "dr=littledog", f"{HEAVY[:-1]},joint/.*/damping:0.035}}")
    assert res["set"]["joint/.*/damping"] == [[0.035]] * 12  # dr=littledog randomizes it
    assert [row["falls"] for row in res["history"]] == [1]


def test_train_adapt_rma_checks_both_phases_under_set(rma_run):
    _, res = rma_run
    assert [row["falls"] for row in res["teacher"]["history"]] == [1]
    assert [row["falls"] for row in res["student"]["history"]] == [1]


def test_adapt_eval(rma_run, configs, tmp_path):
    res = s2r(configs, tmp_path, "adapt", "eval", f"run={rma_run[0]}", "targets=[tiny]", "episodes=1", "nthread=1",
              "calibration.at_s=0.2", "calibration.duration_s=0.3", "calibration.dr_episodes=1",
              "calibration.member_episodes=1", "calibration.correlation_episodes=3", "latency.duration_s=0.4",
              "latency.jump_s=0.2", "latency.episodes=1", "latency.jumps={payload:{body/@base/mass:'*1.2'}}",
              "set={body/@base/mass:'*1.5'}", f"sysid_run={rma_run[0]}")
    assert res["set"] == {"body/@base/mass": "*1.5"}
    assert {r["method"] for r in res["pooled"]} == {"adaptive", "sysid", "oracle"}
    # the latency episodes start from set=: the payload jump (to x1.2) takes mass away
    assert res["latency"]["payload"]["truth_step"] < 0


def test_bench_sim_set_wins_over_its_randomization(configs, tmp_path):
    res = s2r(configs, tmp_path, "bench", "sim", "num_envs=2", "steps=2", "repeats=1", "nthread=1",
              "set={joint/.*/damping:0.035}")
    assert res["set"]["joint/.*/damping"] == [[0.035]] * 12


def test_bench_train(configs, tmp_path):
    res = s2r(configs, tmp_path, "bench", "train", *TRAIN, "repeats=2", "time_to_walk=false",
              "set={joint/.*/damping:0.035}")
    assert res["set"]["joint/.*/damping"] == [[0.035]] * 12
    assert len(res["ratio_repeats"]) == 2 and res["control_ratio"] > 0


def test_demo(configs, tmp_path):
    res = s2r(configs, tmp_path, "demo", "boards=[flat]", "duration_s=0.4", "episodes=1", "methods=[]", "sysid=false",
              "residual=false", "target=tiny", "nthread=1", HEAVY)
    assert res["tour"]["falls"] == 1
    assert [r["fell"] for r in _episodes(tmp_path / "heldout")] == [True]


def test_adapt_signed_derivative(configs, tmp_path):
    res = s2r(configs, tmp_path, "adapt", "signed_derivative", "max_trials=1", "set={body/trunk/mass:2.5}")
    assert res["set"] == {"body/trunk/mass": [[2.5]]}  # over littledog_payload's heavier trunk


@pytest.mark.parametrize("args, line", [
    (["run", "num_envs=abc"], "s2r: error: num_envs=abc: expected an integer"),
    (["train", "num_env=16"], "s2r: error: num_env=16: no such key in the train config (did you mean 'num_envs'?)"),
    (["train", "policy.num_step=3"], "s2r: error: policy.num_step=3: no such key in policy of the train config"),
    (["eval", "episodes=2.5"], "s2r: error: episodes=2.5: expected an integer"),
    (["rollout", "duration_s=abc"], "s2r: error: duration_s=abc: expected a number"),
    (["run", "video=yes"], "s2r: error: video=yes: expected true or false"),
    (["dr", "show", "set={body/trunk/mass:3}"], "s2r: error: set={body/trunk/mass:3}: no such key in the dr show"),
])
def test_a_wrong_type_or_misspelt_key_is_one_line_naming_it(args, line, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([*args, f"hydra.run.dir={tmp_path}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 1 and len(err) == 1 and err[0].startswith(line), err


def _episodes(run: Path) -> list[dict]:
    return json.loads((run / "episodes.json").read_text())
