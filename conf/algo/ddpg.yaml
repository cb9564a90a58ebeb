# @package _global_
# Deep deterministic policy gradient (TorchRL DDPGLoss), reference for ddpg_coord.
total_frames: 20000
frames_per_batch: 200
algo:
  name: ddpg
  recipe: loco.algos.ddpg
  gamma: 0.99
  tau: 0.005
  lr_actor: 1.0e-3
  lr_critic: 1.0e-3
  utd_ratio: 1.0
  loss_function: l2
  twin_critics: false      # true: TD3 (TorchRL TD3Loss; Fujimoto et al. 2018)
  policy_noise: 0.1        # TD3 target-policy noise std (action units) ...
  noise_clip: 0.2          # ... clipped to +-noise_clip
  actor_delay: 1           # actor steps every actor_delay-th update (TD3: 2)
  bc_alpha: null           # a number: TD3+BC anchor to the buffer's actions (Fujimoto & Gu
                           # 2021, alpha 2.5 there; loco/objectives/bc_anchor.py)
  hidden: [256, 256]
  activation: relu
  exploration:
    kind: gaussian         # gaussian (AdditiveGaussianModule) | ou (OrnsteinUhlenbeckProcessModule)
    sigma_init: 0.2
    sigma_end: 0.05
    annealing_frames: 20000
    ou_theta: 0.15
