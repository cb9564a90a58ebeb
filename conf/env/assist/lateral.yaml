# Training assist (loco/envs/assist.py): springs and dampers that hold the 3D body nearly
# planar (pelvis sideways / yaw, hip adduction), for a gait learnt on the planar twin; lower
# `scale` to 0 over a list of runs (benchmarks/walk_assist_stages.py). Not in paper 000.
# With scale 1 the planar walker walks 10 s from 8 of 10 mid-gait starts; at 0.6 it falls.
# Self-paced within one run: +env.assist.adapt={target_steps:400,step:0.05,window:10}
# (each 10 finished episodes averaging >= 400 steps lower `scale` by 0.05; train.log), or by
# distance walked, {target_m:3.0,...} (mean forward metres: under the springs a policy can
# survive a whole episode without walking, session 16); raise_below gives it back.
# Per episode: +env.assist.draw=[0.0,1.0] (each episode at scale * U(0, 1), drawn at reset).
# Only at the start: +env.assist.fade_s=2.0 (each episode's assist fades to 0 over 2 s; a gait
# initiation help; trained on, the walker came to lean on it: walk_init_fade.md).
scale: 1.0
stiffness:            # N/m (pelvis_tz), N m/rad (the rest)
  pelvis_tz: 5000.0
  pelvis_list: 2000.0
  pelvis_rotation: 2000.0
  hip_adduction_r: 500.0
  hip_adduction_l: 500.0
damping:              # N s/m, N m s/rad
  pelvis_tz: 500.0
  pelvis_list: 200.0
  pelvis_rotation: 200.0
  hip_adduction_r: 20.0
  hip_adduction_l: 20.0
