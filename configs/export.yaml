# s2r export run=DIR: ONNX + TorchScript + deployment metadata of a trained policy
run: ???          # the run directory of `s2r train`
out: null         # default: <run>/export
hydra:
  run:
    dir: outputs/export/${now:%Y-%m-%d_%H-%M-%S}_${pid:}
  job:
    chdir: false
