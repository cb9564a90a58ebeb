# @package _global_
# Paper 002: PPO + imitation for the transfemoral amputee (section 3, Table 3.2). The
# imitation reward (0.6 imitation + 0.4 goal, Eq. 3.4) is the env's: conf/env/amputee_walk.yaml.
defaults:
  - override /env: amputee_walk
total_frames: 1024000
frames_per_batch: 2048      # rollout per iteration (not in Table 3.2: assumed)
eval_every: 20480
checkpoint_every: 20480
collector:
  init_random_frames: 0
algo:
  name: ppo_imitation
  recipe: loco.algos.ppo_imitation
  action_dist: multibinary  # multibinary (paper 002's choice) | gaussian | beta
  gaussian_squash: tanh     # gaussian only: tanh (TanhNormal) | clip (clipped likelihood)
  init_log_std: -0.5        # gaussian only: initial state-independent log-std
  gamma: 0.999              # Table 3.2
  gae_lambda: 0.9           # Table 3.2 ("PPO delta" 0.9, the GAE lambda of [5])
  lr: 3.0e-4                # not in Table 3.2: assumed (Adam)
  clip_epsilon: 0.2         # Table 3.2, Eq. 3.1
  epochs: 4                 # Table 3.2: optimisation epochs per batch
  minibatch_size: 512       # Table 3.2: PPO batch size
  entropy_coeff: 0.01       # Table 3.2
  critic_coeff: 0.5
  loss_critic_type: l2
  normalize_advantage: true
  max_grad_norm: 0.5
  hidden: [312, 312]        # Table 3.2: 2 hidden layers of 312
  activation: tanh          # Table 3.2
  value_hidden: ${.hidden}  # separate value network, same shape
  value_activation: ${.activation}
  bc_pretrain: false        # true: before PPO, clone the prosthesis-motor outputs onto a PD
                            # tracker of the reference knee/ankle angles (loco.algos.bc_prior;
                            # muscles have no expert); needs env.observe_phase=true
  bc:
    frames: 20480           # states collected (policy muscles, expert motors)
    epochs: 10
    minibatch: 512
    lr: 1.0e-3
    kp: 2.0                 # control units per rad (x 150 Nm motor: 300 Nm/rad)
    kd: 0.05                # control units per rad/s
