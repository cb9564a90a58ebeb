name: stand_paper004
frames: 1340000
paper: '004'
task: Stand, 3D 22-muscle body, 5 s episodes from the standing keyframe
departs: TD3 twin critics, 5-step targets and LayerNorm in the critics (not in the paper); a gamma 0.995 refinement stage
figure: 4.98 s mean standing time over 35 milestone episodes; 4.96 s over 200 fresh episodes (194 stood the full 5 s)
success:
  metric: seconds
  at_least: 4.0
  label: stood 4 s
measured: 'python -m loco.evaluate agent=stand_paper004 episodes=35: 5.00 s mean (35 of 35 stood 5 s)'
made_by: python -m loco.train +experiment=stand_paper004
source: one run of that command from scratch (seed 0), checkpoints/last.pt at 1,340,000 frames
