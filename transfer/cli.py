"""The `s2r` command: robot utilities with plain flags, experiments as Hydra apps.

    s2r robot list | show NAME [--json] | check NAME_OR_PATH | add PATH --name NAME
    s2r run robot=littledog controller=trot terrain=flat duration_s=10
    s2r bench sim robot=littledog num_envs=512
    s2r dr show robot=littledog dr=wide
    s2r rollout robot=littledog controller=excite target=littledog_b episodes=5 out=target.mcap
    s2r log info target.mcap
    s2r residual fit robot=littledog logs=[target.mcap]; s2r residual eval model=residual.pt logs=[heldout.mcap]
    s2r adapt signed_derivative robot=littledog target=littledog_payload
    s2r run -m robot=hopper,littledog      # Hydra multirun

Experiment subcommands take Hydra overrides (`key=value`, `-m`), write their resolved
config and `results.json` into the run directory, and turn user mistakes (an unknown
robot, a bad Param, a misspelt key, a value of the wrong type: `transfer.apps.config_checks`)
into one line on stderr and exit status 1, without a traceback. Every app that builds a
simulation takes `set={addr: value}`: ad-hoc Params that win over the target's, the DR's.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

from robots.errors import UserError, did_you_mean

# offscreen rendering through EGL where the machine has it (set before mujoco loads)
os.environ.setdefault("MUJOCO_GL", "egl")
# configs/hydra/launcher/ray.yaml replaces the Ray plugin's `ray` on purpose (project defaults,
# still checked against the plugin's schema): Hydra warns about that, four times per sweep
warnings.filterwarnings("ignore", message=r"\s*'hydra/launcher/ray' is validated against ConfigStore schema")
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"

# subcommand words -> (module whose `main()` is the Hydra app (its config: configs/<name>.yaml), what it does)
APPS: dict[tuple[str, ...], tuple[str, str]] = {
    ("run",): ("transfer.apps.run", "run a baseline controller on a robot and board: speed, falls, plot, video"),
    ("demo",): ("transfer.apps.demo", "the main job (make demo)"),
    ("eval",): ("transfer.apps.eval", "controllers and trained policies on every member of a held-out target"),
    ("train",): ("transfer.apps.train", "train a policy (PPO or SAC on rsl_rl; adapt=rma: teacher and student)"),
    ("robustness",): ("transfer.apps.robustness", "perceptive policies' success against map offset and scan latency"),
    ("export",): ("transfer.apps.export", "a trained policy as ONNX + TorchScript with deployment metadata"),
    ("rollout",): ("transfer.apps.rollout", "record a controller or excitation under a target to MCAP"),
    ("play",): ("transfer.apps.play", "watch a policy run, a controller or a log: the viewer, or an mp4/GIF"),
    ("sysid",): ("transfer.apps.sysid_app", "identify Params from logs: values, 95% intervals, flags, a DR around them"),
    ("residual", "fit"): ("transfer.apps.residual_fit", "learn a gated residual dynamics model from target logs"),
    ("residual", "eval"): ("transfer.apps.residual_eval", "nominal / identified / sim + residual on held-out logs"),
    ("adapt", "eval"): ("transfer.apps.adapt_eval", "adaptive vs dr vs oracle vs none on held-out targets"),
    ("adapt", "signed_derivative"): ("transfer.apps.adapt_signed_derivative",
                                     "LittleDog's signed-derivative policy search on a maneuver"),
    ("dr", "show"): ("transfer.apps.dr_show", "a DR config's terms with their absolute bounds"),
    ("target", "show"): ("transfer.apps.target_show", "a held-out target's values and its coverage by a DR"),
    ("target", "make"): ("transfer.apps.target_make", "write a robot's held-out target <robot>_b for editing"),
    ("experiment", "hopper_dr"): ("transfer.apps.hopper_dr", "the seed's 1-D hopper domain-randomization experiment"),
    ("bench", "sim"): ("transfer.apps.bench_sim", "raw mujoco.batch vs framework env-step throughput"),
    ("bench", "train"): ("transfer.apps.bench_train", "raw physics vs collection with the policy, update time, time to walk"),
}
# utility subcommands with plain flags -> (module whose `main(argv)` runs them, what they do)
UTILITIES: dict[str, tuple[str, str]] = {
    "robot": ("robots.cli", "list | show NAME | check NAME_OR_PATH | add PATH --name NAME (s2r robot -h)"),
    "report": ("transfer.apps.report_runs", "DIR: one per-body report over every run under DIR"),
    "log": ("transfer.apps.log_info", "info FILE: a rollout log's robot, episodes, signals, rates, recovery"),
}


def usage() -> str:
    """The help text: every command, from the two tables above."""
    rows = [(name, text) for name, (_, text) in UTILITIES.items()]
    rows += [(" ".join(words), text) for words, (_, text) in APPS.items()]
    width = max(len(name) for name, _ in rows) + 2
    lines = ["usage: s2r COMMAND ...", "", "commands:"] + [f"  {name:{width}s}{text}" for name, text in rows]
    lines += ["", "Experiment commands take Hydra overrides (key=value, -m for sweeps); see the README."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        sys.exit(0 if argv else 2)
    if argv[0] in UTILITIES:
        import importlib

        utility = importlib.import_module(UTILITIES[argv[0]][0])
        _guard(lambda: utility.main(argv[1:]))
        return
    for words, (module, _) in sorted(APPS.items(), key=lambda kv: -len(kv[0])):
        if tuple(argv[: len(words)]) == words:
            _run_app(words, module, _with_user_configs(_positional(words, argv[len(words) :])))
            return
    known = sorted({" ".join(w) for w in APPS} | set(UTILITIES))
    print(f"s2r: unknown command {' '.join(argv[:2])!r}{did_you_mean(argv[0], known)}; "
          f"commands: {', '.join(known)}", file=sys.stderr)
    sys.exit(2)


# apps whose first positional argument names a config: s2r target show NAME, s2r target make ROBOT
POSITIONAL = {("target", "show"): "target", ("target", "make"): "robot"}


def _positional(words: tuple[str, ...], args: list[str]) -> list[str]:
    if words in POSITIONAL and args and "=" not in args[0] and not args[0].startswith("-"):
        return [f"{POSITIONAL[words]}={args[0]}", *args[1:]]
    return args


def _run_app(words: tuple[str, ...], module: str, args: list[str]) -> None:
    import importlib

    _guard(lambda: _check_choices(args))
    app = importlib.import_module(module)
    sys.argv = [f"s2r {' '.join(words)}", *args]
    _guard(lambda: _composed(app.main, " ".join(words)))


def _composed(main, command: str) -> None:
    """Run a Hydra main; an override Hydra cannot compose (a misspelt key, bad syntax) is a UserError."""
    from hydra.errors import ConfigCompositionException, OverrideParseException

    from transfer.apps.config_checks import override_error

    # Hydra prints its own errors over several lines and exits; this lets them reach the handler below
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")
    try:
        main()
    except (ConfigCompositionException, OverrideParseException) as err:
        raise UserError(override_error(err, command)) from None


def _with_user_configs(args: list[str]) -> list[str]:
    """Add the user robot directory's configs, and the generated ones of the robots named, to Hydra's search path."""
    from robots.registry import user_dir
    from transfer.apps.generated_configs import generate_missing, named

    if any(a.startswith("hydra.searchpath") for a in args):
        return args
    configs = user_dir() / "configs"
    dirs = [configs] if configs.is_dir() else []
    targets = named(args, "target") + [t.strip(" []'\"") for t in named(args, "targets")]
    generated = generate_missing(named(args, "robot"), targets, [CONFIG_DIR, *dirs])
    dirs += [generated] if generated is not None else []
    if dirs:
        # beside the user's overrides: argparse takes them only as one run (`-m a=1 --cfg job`)
        at = next((i for i, a in enumerate(args) if "=" in a and not a.startswith("-")), len(args))
        args = [*args[:at], f"hydra.searchpath=[{','.join(f'file://{d}' for d in dirs)}]", *args[at:]]
    return args


def _config_dirs(args: list[str]) -> list[Path]:
    dirs = [CONFIG_DIR]
    for a in args:
        if a.startswith("hydra.searchpath=["):
            dirs += [Path(p.removeprefix("file://")) for p in a[len("hydra.searchpath=[") : -1].split(",")]
    return dirs


def _check_choices(args: list[str]) -> None:
    """A config-group override naming no config (robot=hoper) is a one-line error."""
    dirs = _config_dirs(args)
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep or key.startswith(("+", "~", "hydra")) or "." in key or "/" in key:
            continue
        groups = [d / key for d in dirs if (d / key).is_dir()]
        if not groups:
            continue
        options = sorted({p.stem for g in groups for p in g.glob("*.yaml")})
        for choice in value.split(","):
            if choice and choice not in options:
                raise UserError(
                    f"{key}={choice}: no such {key}{did_you_mean(choice, options)}; "
                    f"choices: {', '.join(options)}"
                )


def _guard(fn) -> None:
    try:
        fn()
    except UserError as err:
        print(f"s2r: error: {err}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
