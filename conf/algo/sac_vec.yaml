# @package _global_
# Vector-reward SAC of paper 000 (sections 2.2 and 3): one Q head per reward term plus an
# entropy head, n-step targets in segments, value rescaling, segment-prioritised replay.
defaults:
  - override /buffer: segment_per
total_frames: 20000
frames_per_batch: 200
algo:
  name: sac_vec
  recipe: loco.algos.sac_vec
  gamma: 0.99
  tau: 0.005
  lr_actor: 3.0e-5          # paper 000 section 3
  lr_critic: 1.0e-4
  lr_alpha: 3.0e-4          # 0 keeps the temperature where it starts (alpha_init, or the
                            #   pretrained run's: a continuation's rising alpha unlearnt the
                            #   gait)
  alpha_init: 1.0
  target_entropy: auto      # auto: -dim A (TorchRL); box: scaled to the action box (-37.2 for
                            #   22 excitations in [0, 1]); or a number
  utd_ratio: 0.1            # segment updates per frame (each update sees batch_size x L steps)
  n_steps: 5
  value_rescale_eps: 1.0e-3 # h(x) = sign(x)(sqrt(|x|+1)-1) + eps x; null disables
  entropy_head: true        # Eq. 16: the entropy bonus is its own reward coordinate
  vector_reward: true       # Eq. 7-9: one Q head per reward term; false: one head on the
                            # env's scalar reward (ablation)
  priority_eta: 0.9
  loss_function: l2
  critic_warmup_frames: 0   # critic-only updates for the first frames (not in paper 000)
  init_excitation: null    # open-loop prior, not in paper 000: the actor starts emitting this
                           # excitation (a list, or the JSON of experiments/scripts/stand_open_loop.py)
  init_std: null           # with it: the initial pre-squash std (null: the network's, ~1)
  pretrained: null          # run dir (its last.pt) or a checkpoint file: start from its
                            #   actor/critic, heads matched by term name
  anchor_weight: null       # a number: + w KL(pi || pi_pretrained) in the actor's loss, which
                            #   keeps a fine-tune near the actor it began from (not in paper
                            #   000; loco/objectives/actor_anchor.py)
  # max_std: a number bounds the pre-squash std (not in paper 000; see loco/models/heads.py)
  actor: {hidden: 256, depth: 4, activation: elu, layer_norm: true, residual: true,
          max_std: null}
  critic: {hidden: 256, depth: 4, activation: relu, layer_norm: true, residual: true}
