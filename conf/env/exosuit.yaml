# Paper 003: soft knee exosuit, one env step = one gait sample (5 strides averaged).
name: exosuit
factory: loco.envs.exosuit.env:make_exosuit_env
device: surrogate          # surrogate (NOT a validated human model) | tcp (a device process)
participant: 1             # surrogate participants 1-5 (Table 3); sent to a tcp device
strides_per_sample: 5      # Appendix E: 5 consecutive steps per gait sample
max_episode_steps: 30      # gait samples per online session (Appendix E)
assist: true               # false: always the safe no-inflation command (baseline)
pressure_kpa: 206.8        # commanded inflation pressure; the safety layer caps it at 206.8
cost:                      # stage cost c = state * eps_s + emg * eps_e (Eq. 10)
  state: 1.0
  emg: 1.0
tcp:
  host: 127.0.0.1
  port: 7878
  timeout_s: 2.0           # per reply; a late reply counts as a lost link
  reconnect_attempts: 3
  reconnect_backoff_s: 0.2
