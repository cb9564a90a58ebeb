# Walk on the planar twin of the 22-muscle body: no hip adduction, the pelvis in the
# sagittal plane.
defaults:
  - walk
  - _self_
name: walk_planar
body: gait14dof22musc_planar
