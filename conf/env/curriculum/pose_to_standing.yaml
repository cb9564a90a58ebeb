# @package env.reference_init_blend_adapt
# Pace the start pose's lower bound from 0.75 toward the standing pose (0) as half of each
# 20 band episodes walk 2 m (loco/envs/tasks/start_curriculum.py); with env/start=push.
paces: blend
start: 0.75
target_m: 2.0
rate: 0.5
raise_below: 0.2
step: 0.05
window: 20
focus: 0.5
