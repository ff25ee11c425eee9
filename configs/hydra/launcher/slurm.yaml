# Slurm through submitit (pip install -e .[slurm]): s2r eval -m hydra/launcher=slurm ...
defaults:
  - submitit_slurm
timeout_min: 120
cpus_per_task: 8
mem_gb: 16
nodes: 1
tasks_per_node: 1
partition: null      # your cluster's partition
