# @package _global_
# Paper 003 (AIP): offline BC on normative walking, then online dHDP per participant,
# one update per gait sample. total_frames = participants x sessions x env.max_episode_steps.
defaults:
  - override /env: exosuit
total_frames: 450          # 5 participants x 3 sessions x 30 gait samples
frames_per_batch: 1        # one gait sample, one update
eval_every: 0              # evaluations are per session (sessions.csv), not Run.evaluate
checkpoint_every: 30       # a multiple of the session length: resume at a session boundary
device: cpu
algo:
  name: aip
  recipe: loco.algos.aip
  hidden: [256, 256]       # Appendix E.3: 2 x 256 ReLU, tanh actor output
  activation: relu
  participants: [1, 2, 3, 4, 5]
  sessions: 3              # per participant, each from the offline policy
  eval_samples: 20         # gait samples per evaluation (~100 steps, Appendix E)
  summary_samples: 5       # gait samples averaged for "start"/"end of training"
  offline:                 # Table 7
    participant: 1
    cycles: 150            # N = 150 normative gait cycles
    episodes: 200
    batch_size: 32
    buffer: 200
    gamma: 0.95            # listed in Table 7; unused by the Eq. 7 loss
    tau: 0.1
    lr: 1.0e-3
    noise: 0.05
    noise_clip: 0.5
    policy_every: 2
  online:                  # Table 8
    noise: 0.01
    noise_clip: 0.1
    batch_size: 5
    buffer: 20
    gamma: 0.95
    tau: 0.4
    lr: 1.0e-3
    policy_every: 2
