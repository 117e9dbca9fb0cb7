# The navigation world, apartment family, training split, static obstacles, 64x64 RGB-D for CPU
# training (128 is the paper's resolution: --set env.nav.resolution=128).
env:
  id: nav
  num_envs: 16
  threads: 2
  nav:
    family: apartment
    split: train
    resolution: 64
    obstacles:
      preset: static
