"""`s2r export run=DIR`: a trained actor as ONNX and TorchScript, with deployment metadata (`policies.export`).

    s2r export run=outputs/train/2026-12-12_20-50-00_4242
    # -> DIR/export/policy.onnx, policy.pt, policy_meta.json
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from policies.export import export
from transfer.apps.common import hydra_app


@hydra_app("export")
def main(cfg: DictConfig, out: Path) -> dict:
    dest = Path(cfg.run) / "export" if cfg.out is None else Path(cfg.out)
    meta = export(Path(cfg.run), dest)
    print(f"exported {meta['robot']} policy ({meta['checkpoint']}, obs {meta['obs_dim']}, "
          f"{len(meta['joint_order'])} joints at {meta['control_rate_hz']:g} Hz) to {dest}")
    return {"onnx": str(dest / "policy.onnx"), "torchscript": str(dest / "policy.pt"), **meta}
