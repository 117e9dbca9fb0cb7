# The hierarchical world-model agent on the navigation world, curriculum static -> mild -> dense.
# CPU preset: 32x32 RGB-D and the small CNN (the paper: 128x128 and resnet18_trunc).
include: [envs/nav_static.yaml, trainers/ppo_nav.yaml, curricula/static_mild_dense.yaml]
seed: 0
env:
  nav:
    resolution: 32
agent:
  name: hwm
  encoder: {backbone: small_cnn, hidden: 128}
loss_weights: {sem: 0.1, reach: 0.5, risk: 0.5, cons: 0.1, latent: 0.1}
