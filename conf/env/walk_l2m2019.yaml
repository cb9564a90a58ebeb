# Walk with osim-rl L2M2019Env's semantics (action order, fibre muscle observations, the
# tabulated target field, reward timing, round rules, INIT_POSE, difficulty 3 by default);
# loco/envs/tasks/walk_l2m2019.py says where they differ from env=walk.
# Every key, its default and meaning: loco/envs/config.py (WalkL2M2019Config).
defaults:
  - schema@_here_: walk_l2m2019
  - start: standing
  - reward: l2m2019_osim
  - _self_
name: walk_l2m2019
