# Optuna (TPE) search over sac_vec's learning rates, maximising the last evaluation return:
#   python -m loco.train -m hydra/sweeper=optuna_lr +algo=sac_vec
# Needs `pip install -e ".[cluster]"` (hydra-optuna-sweeper). Runs on whatever launcher is
# chosen (basic: one job after another; hydra/launcher=submitit_slurm: n_jobs at a time).
# The objective is the value loco.train's task function returns: the run's best
# `eval_return` (Run.best_return, eval.csv; -inf without evaluations), so keep
# eval_every > 0. Keys: hydra_plugins.hydra_optuna_sweeper.
defaults:
  - optuna                    # the plugin's schema (OptunaSweeperConf)
  - override sampler: tpe
direction: maximize
study_name: loco_lr
storage: null                 # e.g. sqlite:///optuna.db to continue a study later
n_trials: 20
n_jobs: 2                     # trials launched together per batch
sampler:
  seed: 0
params:
  algo.lr_actor: tag(log, interval(1e-5, 1e-3))
  algo.lr_critic: tag(log, interval(3e-5, 3e-3))
