# Jobs as one Slurm job array through submitit (pip install -e .[slurm]), from a login node:
#   s2r train -m hydra/launcher=slurm hydra.launcher.partition=<yours> seed=0,1,2,3 nthread=8
# The sweep's process submits the array (sbatch) and waits for every job, so keep it running
# (tmux); the sweep dir must lie on a file system the nodes share. Each job runs this
# checkout's Python on its node; its log is in <sweep dir>/.submitit/<array id>_<index>/.
# Give a job's simulator its cores (nthread=cpus_per_task): nthread=null counts the node's
# cores, not the job's. Extra sbatch flags: hydra.launcher.additional_parameters={qos: high}.
defaults:
  - submitit_slurm
timeout_min: 120         # --time; a training's time_budget_s is 900 s by default
cpus_per_task: 8
mem_gb: 16
nodes: 1
tasks_per_node: 1
partition: null          # --partition: your cluster's (null: its default)
array_parallelism: 64    # jobs of the array running at once
