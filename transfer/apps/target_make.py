"""`s2r target make ROBOT`: write the robot's held-out target `<robot>_b` where you can edit it.

    s2r target make go1              # -> s2r_robots/configs/target/go1_b.yaml
    s2r target make go1 force=true   # overwrite an edited one

The target written is the one `target=<robot>_b` resolves to: the robot's own file, or
the one generated from LittleDog's littledog_b (`transfer.robot_defaults.target_for`:
the B boards scaled by the robot's leg, weaker and delayed actuators, a heavier base,
slicker ground). The file lands in the user dir's `configs/target/`, which Hydra
searches before the generated one, so every later `target=<robot>_b` reads the edit.
"""

from __future__ import annotations

from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError
from robots.registry import user_dir
from transfer.apps.common import hydra_app
from transfer.targets import Target


@hydra_app("target_make")
def main(cfg: DictConfig, out: Path) -> dict:
    config = OmegaConf.to_container(cfg.target, resolve=True)
    assert isinstance(config, dict)
    target = Target.from_config(config)  # a target that does not load is not written
    path = user_dir() / "configs" / "target" / f"{cfg.robot.name}_b.yaml"
    if path.exists() and not cfg.force:
        raise UserError(f"{path} exists; edit it, or pass force=true to overwrite it")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# the held-out target of {cfg.robot.name} (s2r target make); edit freely\n"
                    + yaml.safe_dump(config, sort_keys=False))
    print(f"wrote {path}: {len(target.members)} members; edit it, then s2r eval robot={cfg.robot.name}")
    return {"path": str(path), "members": len(target.members)}
