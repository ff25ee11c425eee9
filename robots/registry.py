"""Where robots live: shipped ones in this package, user ones in a robot directory.

A robot is a folder with `robot.yaml` (see `robots.meta`). Shipped robots sit beside
this file; user robots (from `s2r robot add`) go to the user robot directory,
`./s2r_robots` by default or `$S2R_ROBOTS`, which also holds `configs/robot/<name>.yaml`
so that the Hydra apps find them through their search path. Nothing is ever written
into the installed package.

    find_robot("littledog")        # Path to .../robots/littledog/robot.yaml
    list_robots()                  # {"hopper": Path, "littledog": Path, ...}
"""

from __future__ import annotations

import os
from pathlib import Path

from robots.errors import UserError, did_you_mean

SHIPPED_DIR = Path(__file__).resolve().parent


def user_dir() -> Path:
    """The user robot directory: $S2R_ROBOTS, else ./s2r_robots."""
    return Path(os.environ.get("S2R_ROBOTS", "s2r_robots")).resolve()


def list_robots() -> dict[str, Path]:
    """Every robot name mapped to its robot.yaml; user robots shadow shipped ones."""
    found: dict[str, Path] = {}
    for root in (SHIPPED_DIR, user_dir()):
        if root.is_dir():
            for yaml_path in sorted(root.glob("*/robot.yaml")):
                found[yaml_path.parent.name] = yaml_path
    return found


def find_robot(name_or_path: str | Path) -> Path:
    """The robot.yaml of a robot name, a robot folder, or a robot.yaml path."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    if path.is_dir() and (path / "robot.yaml").is_file():
        return path / "robot.yaml"
    robots = list_robots()
    if str(name_or_path) in robots:
        return robots[str(name_or_path)]
    if path.suffix in (".xml", ".urdf", ".mjcf"):
        raise UserError(
            f"{name_or_path}: a bare model file is not a robot; import it first with "
            f"`s2r robot add {name_or_path} --name NAME`"
        )
    raise UserError(
        f"unknown robot {str(name_or_path)!r}{did_you_mean(str(name_or_path), robots)}; "
        f"known robots: {', '.join(robots) or 'none'} (add one with `s2r robot add`)"
    )
