# @package _global_
# Proximal policy optimisation (TorchRL ClipPPOLoss + GAE), reference for ppo_imitation.
total_frames: 204800
frames_per_batch: 2048
eval_every: 20480
checkpoint_every: 20480
collector:
  init_random_frames: 0
algo:
  name: ppo
  recipe: loco.algos.ppo
  gamma: 0.9
  gae_lambda: 0.95
  lr: 1.0e-3
  clip_epsilon: 0.2
  epochs: 10
  minibatch_size: 64
  entropy_coeff: 0.0
  critic_coeff: 0.5
  loss_critic_type: l2
  normalize_advantage: true
  max_grad_norm: 0.5
  hidden: [64, 64]
  activation: tanh
  init_log_std: -0.5
