# @package _global_
# Paper 004: DDPG with mini-observers, K policies and a coordination network, staged
# training (2 policies trained separately, aggregation, pool expansion, refinement).
defaults:
  - override /env: stand
total_frames: 200000
frames_per_batch: 500
eval_every: 10000
checkpoint_every: 10000
eval_episodes: 5
collector:
  init_random_frames: 0
algo:
  name: ddpg_coord
  recipe: loco.algos.ddpg_coord
  gamma: 0.99
  tau: 0.005
  lr_actor: 1.0e-4
  lr_critic: 1.0e-3
  utd_ratio: 0.25
  loss_function: l2
  twin_critics: false      # true: TD3 (TorchRL TD3Loss; Fujimoto et al. 2018), not in paper 004
  policy_noise: 0.1        # TD3 target-policy noise std (action units) ...
  noise_clip: 0.2          # ... clipped to +-noise_clip
  actor_delay: 1           # actor steps every actor_delay-th update (TD3: 2)
  bc_alpha: null           # a number: TD3+BC anchor to the buffer's actions (Fujimoto & Gu
                           # 2021, alpha 2.5 there; loco/objectives/bc_anchor.py), not in paper 004
  n_policies: 2            # policies before any `expand` stage
  latent: 16               # per mini-observer
  observer_hidden: [32]
  policy_hidden: [128, 128]
  coord_hidden: [64]
  activation: relu
  critic_hidden: [256, 256]
  critic_layer_norm: false # LayerNorm after each critic hidden layer (not in paper 004)
  milestone_episodes: 35   # paper 004 section 3: 35 test episodes per milestone
  critic_warmup_frames: 0  # per stage: critic-only updates for this many frames first
                           # (a stage's `critic_warmup_frames` overrides it)
  init_excitation: null    # open-loop prior, not in paper 004: every policy starts emitting
                           # this excitation (a list, or the JSON of stand_open_loop.py)
  exploration:
    kind: ou
    sigma_init: 0.2
    sigma_end: 0.05
    annealing_frames: 200000
    ou_theta: 0.15
  # section 2.3; frames must add up to total_frames (paper: 10,000 steps per policy).
  # expand: `coordinator: widen` keeps the actor's output (default rebuild: a fresh one);
  # any stage: `lr_actor` / `lr_critic` override the rates above for that stage
  stages:
    - {name: policy0, kind: train_policy, policy: 0, frames: 10000, random_frames: 1000}
    - {name: policy1, kind: train_policy, policy: 1, frames: 10000, random_frames: 1000}
    - {name: aggregate, kind: aggregate, frames: 60000}
    - {name: expand, kind: expand, copy_from: 0, frames: 60000}
    - {name: refine, kind: refine, frames: 60000, freeze_observers: true}
