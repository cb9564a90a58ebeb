# loco's preset for SLURM through Hydra's submitit launcher (hydra-submitit-launcher):
#   python -m loco.train -m hydra/launcher=slurm hydra.launcher.partition=<yours> \
#       +algo=sac_vec seed=0,1,2
# It is the plugin's `submitit_slurm` config with loco's defaults; `hydra/launcher=submitit_slurm`
# works too (the plugin's own defaults) and takes the same keys. One sweep job = one SLURM
# array task running one loco training; its run folder is multirun/<algo>/<date>/<job num>.
# Needs `pip install -e ".[cluster]"` in a venv the login and compute nodes both see.
defaults:
  - submitit_slurm          # schema: hydra_plugins.hydra_submitit_launcher.config.SlurmQueueConf
  - _self_
# Documented cluster keys (sbatch option each becomes):
partition: null             # --partition (required on most clusters)
account: null               # --account
qos: null                   # --qos
timeout_min: 240            # --time in minutes; a job past it is killed: resume=<run dir>
nodes: 1                    # --nodes: a loco run is one process plus its collector workers
tasks_per_node: 1           # --ntasks-per-node: keep 1 (one training per array task)
cpus_per_task: 8            # --cpus-per-task: learner + collector workers (collector=multi)
gpus_per_node: 0            # --gpus-per-node: 1 with device=cuda
mem_gb: 16                  # --mem, GB per node
array_parallelism: 32       # --array=0-N%32: at most this many sweep jobs run at once
constraint: null            # --constraint
exclude: null               # --exclude
gres: null                  # --gres (instead of gpus_per_node on older SLURM)
signal_delay_s: 120         # USR1 this long before the time limit
max_num_timeout: 0          # submitit re-queues a timed-out job this many times, and the
                            # job starts from scratch: keep 0 and resume=<run dir> by hand
additional_parameters: {}   # any other sbatch option, e.g. {mail-type: END, mail-user: me@x}
setup: null                 # shell lines run before srun, e.g.
                            # ["module load cuda", "source /path/to/loco/.venv/bin/activate"]
submitit_folder: ${hydra.sweep.dir}/.submitit/%j   # sbatch scripts, job logs, pickled jobs
