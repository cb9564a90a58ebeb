# AmputeeWalk (paper 002) on the transfemoral amputee (15 muscles + powered knee/ankle).
# Every key, its default and meaning: loco/envs/config.py (AmputeeWalkConfig).
defaults:
  - schema@_here_: amputee_walk
  - start: standing
  - reward: amputee_imitation
  - _self_
name: amputee_walk
imitation:
  joints: [hip_flexion_r, knee_angle_r, ankle_angle_r, hip_flexion_l, knee_angle_l, ankle_angle_l]
