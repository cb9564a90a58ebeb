# TorchRL's RayCollector (torchrl.collectors.distributed): num_workers Ray actors, each
# running one TorchRL Collector over the task's batched worlds (env.num_worlds). Every
# learner batch (one metrics row) holds frames_per_batch frames: frames_per_batch /
# num_workers from each worker, so frames_per_batch must be a multiple of
# num_workers * env.num_worlds. Policy weights are pushed to all workers after each
# update (collector.update_policy_weights_()); batches come back to the learner, which
# checks them and extends its own replay buffer. Needs `pip install -e ".[ray]"`.
name: ray
num_workers: 2
address: ""                 # "": start a private single-node Ray cluster for this run;
                            # "auto" or "<head ip>:6379": join a running cluster (`ray start`)
frames_per_worker: null     # frames per worker per learner batch; null: frames_per_batch /
                            # num_workers (a set value must equal it: a mismatch is an error)
num_cpus_per_worker: 1      # Ray resources each worker actor reserves
num_gpus_per_worker: 0
init_random_frames: 1000    # uniform random actions first (split evenly over the workers)
connect_timeout_s: 300      # s to wait for workers to join the weight sync / answer a ping
# Local cluster only (address ""): keep Ray light on a small machine.
local:
  num_cpus: null            # CPUs the local cluster offers; null: num_workers * num_cpus_per_worker
  object_store_memory_mb: 200
  include_dashboard: false
  worker_niceness: 0        # Ray's default 15 starves the samplers behind the learner
log_to_driver: false        # true: print worker stdout/stderr in the learner's terminal
runtime_env: null           # Ray runtime_env for a remote cluster, e.g. {working_dir: .}
                            # (null: loco must be installed on every node)
