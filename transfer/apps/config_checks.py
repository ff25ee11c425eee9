"""Checks of the sizes and durations every app reads from its config, before it runs.

    check_config(cfg)   # UserError naming the key: num_envs=abc, num_envs=2.5, duration_s=0 ...

Hydra parses `num_envs=abc` as a string and `num_envs=2.5` as a float; the apps read
them with `int(...)`, which would raise a traceback or round silently. Each key below is
checked where a config has it (at the top level): its type (a whole number where a count
is meant, a number where a quantity is), and its range. `None` passes where the config
means "the default" by it (nthread, duration_s of eval).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from robots.errors import UserError


@dataclass(frozen=True)
class Rule:
    """A number's type ('int' or 'float') and its closed range [low, high]; low_open excludes low."""

    kind: str
    low: float
    high: float = float("inf")
    low_open: bool = False
    what: str = ""


MAX_ENVS = 1 << 16
RULES: dict[str, Rule] = {
    "num_envs": Rule("int", 1, MAX_ENVS, what="parallel environments"),
    "episodes": Rule("int", 1, 1_000_000, what="episodes"),
    "eval_episodes": Rule("int", 1, 1_000_000, what="episodes of each nominal check"),
    "max_iterations": Rule("int", 1, 10**9, what="learning iterations"),
    "eval_every": Rule("int", 1, 10**9, what="iterations between nominal checks"),
    "repeats": Rule("int", 1, 1000),
    "history_len": Rule("int", 0, 10_000),
    "nthread": Rule("int", 1, 1024, what="physics threads"),
    "torch_threads": Rule("int", 1, 1024),
    "seed": Rule("int", 0, 2**63 - 1),
    "num_seeds": Rule("int", 1, 1_000_000),
    "duration_s": Rule("float", 0, low_open=True, what="seconds"),
    "eval_duration_s": Rule("float", 0, low_open=True, what="seconds"),
    "time_budget_s": Rule("float", 0, low_open=True, what="seconds"),
    "train_budget_s": Rule("float", 0, what="seconds"),
    "window_s": Rule("float", 0, low_open=True, what="seconds"),
    "horizon_s": Rule("float", 0, low_open=True, what="seconds"),
}


def check_value(key: str, value: Any, rule: Rule) -> None:
    """UserError if value does not satisfy rule (None passes: the app's default)."""
    if value is None:
        return
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    if rule.kind == "int" and not (numeric and float(value).is_integer()):
        raise UserError(f"{key}={value!r} is not a whole number{_of(rule)}")
    if not numeric:
        raise UserError(f"{key}={value!r} is not a number{_of(rule)}")
    if value != value or (value < rule.low or (rule.low_open and value == rule.low)) or value > rule.high:
        low = f"> {rule.low:g}" if rule.low_open else f">= {rule.low:g}"
        high = "" if rule.high == float("inf") else f" and <= {rule.high:g}"
        raise UserError(f"{key}={value!r} is out of range{_of(rule)}: it must be {low}{high}")


def check_config(cfg: DictConfig) -> None:
    """Every mandatory value (`???`) given, and every top-level key of cfg that RULES knows in range."""
    from omegaconf import OmegaConf

    missing = sorted(k for k in OmegaConf.missing_keys(cfg) if not k.startswith("hydra"))
    if missing:
        raise UserError(f"{missing[0]} is required: give {missing[0]}=... on the command line"
                        + (f" (also missing: {', '.join(missing[1:])})" if len(missing) > 1 else ""))
    for key, rule in RULES.items():
        if key in cfg:
            check_value(key, cfg.get(key), rule)


def _of(rule: Rule) -> str:
    return f" ({rule.what})" if rule.what else ""
