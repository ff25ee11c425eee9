# Jobs as Ray tasks (pip install -e .[ray]):
#   s2r run -m hydra/launcher=ray robot=hopper,littledog duration_s=1 video=false
# No address: a local Ray instance on this machine's cores, started and stopped with the sweep.
# A cluster: run the sweep on one of its nodes with hydra.launcher.ray.init.address=auto; every
# node needs this checkout installed at the same path, and the sweep dir on a shared file system.
# Each job takes `remote.num_cpus` of Ray's cores; give its simulator as many threads
# (nthread=4 hydra.launcher.ray.remote.num_cpus=4): nthread=null takes every core of the node.
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null              # null: start a local instance; auto: the running cluster
    num_cpus: null             # null: every core of this machine (local instance only)
    include_dashboard: false
  remote:
    num_cpus: 1                # Ray cores per job
    max_retries: 0             # a crashed job is reported, not silently re-run
