# Training assist (loco/envs/assist.py; keys: loco/envs/config.py AssistConfig): springs and
# dampers that hold the 3D body nearly planar (pelvis sideways / yaw, hip adduction), for a
# gait learnt on the planar twin; not in paper 000, and results under it are not results of
# the unassisted body. Lower `scale` to 0 over stages, or within a run with `adapt`
# (env.assist.adapt={target_m:3.0,step:0.05,window:20}: each window of finished episodes
# averaging 3 m forward lowers the scale by 0.05; raise_below gives it back). Per episode:
# env.assist.draw=[0.0,1.0] (each episode at scale * U(0, 1)); only at the start:
# env.assist.fade_s=2.0 (each episode's assist fades to 0 over 2 s).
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
adapt: null
draw: null
fade_s: null
