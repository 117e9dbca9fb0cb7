# The hierarchical world-model agent on the navigation world, curriculum static -> mild -> dense.
# CPU preset: 32x32 RGB-D and the small CNN (the paper: 128x128 and resnet18_trunc).
include: [envs/nav_static.yaml, trainers/ppo_nav.yaml, curricula/static_mild_dense.yaml]
seed: 0
env:
  nav:
    resolution: 32
    # STOP away from the goal costs 1.0 (= |slack| / (1 - gamma)): without it quitting at once
    # beats a random walk's slack, and PPO collapsed onto STOP on ppo_nav seeds 4, 7, 9 by 30k
    # steps (agents/src/prior.rs, src/collapse.rs). It is not enough on every seed: a random
    # walk pays it too when it stops later, and some seeds still dip to episodes of 1-5 steps
    # around 40k (docs/measurements-2026-12.md, collapse check).
    reward: {failed_stop_penalty: 1.0}
agent:
  name: hwm
  encoder: {backbone: small_cnn, hidden: 128}
  # The initial policy's STOP, forward, left, right: early episodes explore instead of ending
  # after four steps on average (a uniform policy's STOP share).
  action_prior: [0.02, 0.34, 0.32, 0.32]
loss_weights: {sem: 0.1, reach: 0.5, risk: 0.5, cons: 0.1, latent: 0.1}
