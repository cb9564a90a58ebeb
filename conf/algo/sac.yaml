# @package _global_
# Soft actor-critic (TorchRL SACLoss), the scalar-reward reference for sac_vec.
total_frames: 20000
frames_per_batch: 200
algo:
  name: sac
  recipe: loco.algos.sac
  gamma: 0.99
  tau: 0.005               # Polyak rate of the target critics
  lr_actor: 3.0e-4
  lr_critic: 3.0e-4
  lr_alpha: 3.0e-4
  alpha_init: 1.0
  target_entropy: auto     # auto: -dim(action); box: scaled to the action box (see sac_vec.yaml)
  utd_ratio: 1.0           # gradient updates per collected frame
  num_qvalue_nets: 2
  loss_function: l2
  hidden: [256, 256]
  activation: relu
