# The navigation world, hm3d family (larger multi-room homes with L-shaped rooms, open doorways
# and clutter; the paper's HM3D), training split, dense obstacles, 64x64 RGB-D for CPU training.
include: nav_dense.yaml
env:
  nav:
    family: hm3d
