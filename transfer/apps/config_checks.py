"""The apps' typed schema: every top-level key's type and range, checked before an app runs.

    check_config(cfg, "train")   # UserError naming the key: num_envs=abc: expected an integer ...
    override_error(err, "train")   # Hydra's "Could not override 'num_env'" as one line, with close matches

Hydra parses `num_envs=abc` as a string, `num_envs=2.5` as a float and `video=yes` as a
string, and composes them without complaint: the schema is what makes the apps' reads
(`cfg.num_envs`, `if cfg.video:`) safe without casts. `RULES` gives each top-level key
its type ('int', 'float', 'bool', 'str', 'list', 'mapping', 'paths': a list or one path,
'scalar': any plain value), the range of a number, and whether null is allowed (it
means "the default" there: nthread, duration_s of rollout). A key means the same in
every app; `APP_RULES` lists the few that mean something else in one app (`residual` is
a switch in demo, a path in train). An integer is an int (16, not 16.0); a number is an
int or a float; a bool never counts as a number.

A misspelt key (`num_env=16`) fails earlier, inside Hydra's composition (the config is
in struct mode): `override_error` turns Hydra's exception into the same one line, with a
did-you-mean over the keys of the node it was aimed at. `tests/test_override_grammar.py`
checks that every app's config is covered.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from robots.errors import UserError, did_you_mean

INF = float("inf")


@dataclass(frozen=True)
class Rule:
    """A key's type and, for a number, its closed range [low, high]; low_open excludes low; optional: null allowed."""

    kind: str
    low: float = -INF
    high: float = INF
    low_open: bool = False
    what: str = ""
    optional: bool = False


MAX_ENVS = 1 << 16
_SECONDS = Rule("float", 0, low_open=True, what="seconds")
_FRACTION = Rule("float", 0, 1)
_THREADS = Rule("int", 1, 1024, what="threads")
_FLAG, _NAME, _LIST, _MAPPING = Rule("bool"), Rule("str"), Rule("list"), Rule("mapping")
_PATH = Rule("str", optional=True, what="null: none")
RULES: dict[str, Rule] = {
    # counts and sizes
    "num_envs": Rule("int", 1, MAX_ENVS, what="parallel environments"),
    "episodes": Rule("int", 1, 1_000_000, what="episodes"),
    "peer_num_envs": Rule("int", 1, 1024, what="environments of the peer comparison"),
    "eval_episodes": Rule("int", 1, 1_000_000, what="episodes of each nominal check"),
    "max_iterations": Rule("int", 1, 10**9, what="learning iterations"),
    "eval_every": Rule("int", 1, 10**9, what="iterations between nominal checks"),
    "train_iterations": Rule("int", 0, 10**9, what="learning iterations"),
    "heldout_every": Rule("int", 1, 10**9, what="chunks between held-out checks"),
    "heldout_episodes": Rule("int", 1, 1_000_000, what="episodes per member of each held-out check"),
    "heldout_target": Rule("str", optional=True, what="a target name; null: none"),
    "adapt_iterations": Rule("int", 0, 10**9, what="learning iterations"),
    "adapt_student_iterations": Rule("int", 0, 10**9, what="learning iterations"),
    "perceptive_iterations": Rule("int", 0, 10**9, what="learning iterations"),
    "repeats": Rule("int", 1, 1000),
    "steps": Rule("int", 1, 10**9, what="env steps"),
    "samples": Rule("int", 1, 10**9, what="draws"),
    "history_len": Rule("int", 0, 10_000),
    "nthread": Rule("int", 1, 1024, what="physics threads; null: all cores", optional=True),
    "torch_threads": _THREADS,
    "torch_update_threads": Rule("int", 1, 1024, what="torch threads of the learner's update; null: torch_threads",
                                 optional=True),
    "seed": Rule("int", 0, 2**63 - 1),
    "num_seeds": Rule("int", 1, 1_000_000),
    "seeds": Rule("int", 1, 1_000_000),
    "max_trials": Rule("int", 1, 10**9, what="trials"),
    "max_windows": Rule("int", 1, 10**9, what="windows; null: all", optional=True),
    "sysid_windows": Rule("int", 1, 10**9, what="windows"),
    "max_iters": Rule("int", 0, 10**6, what="iterations"),
    "rounds": Rule("int", 1, 10**6),
    "contact_window": Rule("int", 0, 10**6, what="control steps"),
    "episode": Rule("int", 0, 10**9, what="episode index"),
    "fps": Rule("int", 1, 10_000, what="frames per second"),
    "gif_fps": Rule("int", 1, 10_000, what="frames per second"),
    "width": Rule("int", 1, 16384, what="pixels"),
    "height": Rule("int", 1, 16384, what="pixels"),
    # durations and quantities
    "duration_s": _SECONDS,
    "eval_duration_s": _SECONDS,
    "time_budget_s": _SECONDS,
    "window_s": _SECONDS,
    "horizon_s": _SECONDS,
    "stride_s": _SECONDS,
    "height_cm": Rule("float", 0, what="cm"),
    "rel_ci": Rule("float", 0, low_open=True),
    "max_diverged_fraction": _FRACTION,
    "walk_success_rate": _FRACTION,
    "val_fraction": _FRACTION,
    # switches
    **dict.fromkeys(["video", "plot", "plots", "baseline", "overwrite", "resume", "report", "retrain", "sysid",
                     "time_to_walk", "force", "gif", "scan"], _FLAG),
    # names and paths
    **dict.fromkeys(["run", "dr_run", "sysid_run", "none_run", "out", "model", "identified", "residual", "member", "method"], _PATH),
    **dict.fromkeys(["floor", "dr_name", "run_dir", "train_dr", "checkpoints"], _NAME),
    **dict.fromkeys(["viewer", "shadows"], Rule("scalar")),  # auto, true or false
    "logs": Rule("paths"),
    "peer": Rule("str", optional=True, what="null: none; gymnasium"),
    # lists
    **dict.fromkeys(["targets", "boards", "params", "walk_command", "train_overrides", "perceptive_overrides",
                     "map_offsets_cm", "latencies_ms"], _LIST),
    # mappings: config groups and blocks of settings
    "set": Rule("mapping", optional=True, what="of Params: set={body/trunk/mass:3.5}"),
    **dict.fromkeys(["methods", "runs", "bounds"], Rule("mapping", optional=True)),
    **dict.fromkeys(["robot", "controller", "target", "terrain", "task", "dr", "policy", "noise", "log", "net",
                     "train", "label", "gate", "to_dr", "calibration", "latency", "maneuver", "sd", "source",
                     "nominal", "hopper", "published", "camera"], _MAPPING),
    "adapt": Rule("mapping", optional=True),
}
APP_RULES: dict[str, dict[str, Rule]] = {
    "demo": {"residual": _FLAG, "methods": _LIST},
    "eval": {"torch_threads": Rule("int", 1, 1024, optional=True)},
    "rollout": {"duration_s": Rule("float", 0, low_open=True, what="seconds; null: the target's", optional=True)},
    "play": {"duration_s": Rule("float", 0, low_open=True, what="seconds; null: the default", optional=True),
             "log": _PATH},
    "sysid": {"method": _NAME, "logs": _LIST},
}
_EXPECTED = {"int": "an integer", "float": "a number", "bool": "true or false", "str": "a name or path",
             "scalar": "a plain value", "list": "a list, e.g. [a,b]", "mapping": "a mapping, e.g. {key: value}",
             "paths": "a path or a list of paths"}


def rules_of(app: str | None) -> dict[str, Rule]:
    """The schema of an app's config (its config name: train, eval, residual_fit, ...)."""
    return {**RULES, **APP_RULES.get(app or "", {})}


def check_value(key: str, value: Any, rule: Rule) -> None:
    """UserError `key=value: expected ...` if value does not satisfy rule."""
    if value is None:
        if rule.optional:
            return
        raise UserError(f"{key}=null: expected {_EXPECTED[rule.kind]}{_of(rule)}")
    if not _is(rule.kind, value):
        raise UserError(f"{key}={_shown(value)}: expected {_EXPECTED[rule.kind]}{_of(rule)}")
    if rule.kind not in ("int", "float"):
        return
    if value != value or (value < rule.low or (rule.low_open and value == rule.low)) or value > rule.high:
        low = f"> {rule.low:g}" if rule.low_open else f">= {rule.low:g}"
        high = "" if rule.high == INF else f" and <= {rule.high:g}"
        raise UserError(f"{key}={_shown(value)}: out of range{_of(rule)}: it must be {low}{high}")


def check_config(cfg: DictConfig, app: str | None = None) -> None:
    """Every mandatory value (`???`) given, and every top-level key of cfg that the app's schema knows of its type."""
    missing = sorted(k for k in OmegaConf.missing_keys(cfg) if not k.startswith("hydra"))
    if missing:
        raise UserError(f"{missing[0]} is required: give {missing[0]}=... on the command line"
                        + (f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else ""))
    for key, rule in rules_of(app).items():
        if key in cfg:
            check_value(key, cfg.get(key), rule)


def override_error(err: Exception, command: str = "") -> str:
    """One line for an exception of Hydra's composition (a misspelt key, bad override syntax, a missing config)."""
    cause = err.__cause__
    key, full_key, parent = (getattr(cause, a, None) for a in ("key", "full_key", "parent_node"))
    if key is not None and isinstance(parent, DictConfig) and "not in struct" in str(cause):
        given = str(err).rpartition("use +")[2].strip() or f"{full_key}=..."
        keys = [str(k) for k in parent.keys() if k != "hydra"]
        node = str(full_key).rpartition(".")[0]
        where = f"{node} of " if node else ""
        return (f"{given}: no such key in {where}the {command + ' ' if command else ''}config"
                f"{did_you_mean(str(key), keys)}; to add a new key give +{given}")
    override = getattr(err, "override", None)  # an OverrideParseException names the override it could not parse
    text = f"{override}: cannot parse this override: {getattr(err, 'message', err)}" if override else str(err)
    text = text.split("\nSee https://hydra.cc", 1)[0].split("\nConfig search path", 1)[0]
    if override is None and isinstance(cause, Exception):
        text += f": {str(cause).splitlines()[0]}"
    return " ".join(text.split())


def _is(kind: str, value: Any) -> bool:
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    containers = (DictConfig, ListConfig, dict, list, tuple)
    return {
        "int": isinstance(value, int) and not isinstance(value, bool),
        "float": number,
        "bool": isinstance(value, bool),
        "str": isinstance(value, (str, int, float)) and not isinstance(value, bool),
        "scalar": not isinstance(value, containers),
        "list": isinstance(value, (ListConfig, list, tuple)),
        "mapping": isinstance(value, (DictConfig, dict)),
        "paths": isinstance(value, (ListConfig, list, tuple, str)),
    }[kind]


def _shown(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (DictConfig, ListConfig)):
        return str(OmegaConf.to_container(value))
    return str(value)


def _of(rule: Rule) -> str:
    return f" ({rule.what})" if rule.what else ""
