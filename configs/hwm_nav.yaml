# The hierarchical world-model agent on the navigation world, curriculum static -> mild -> dense.
# CPU preset: 32x32 RGB-D and the small CNN (the paper: 128x128 and resnet18_trunc).
include: [envs/nav_static.yaml, trainers/ppo_nav.yaml, curricula/static_mild_dense.yaml]
seed: 0
env:
  nav:
    resolution: 32
    # STOP away from the goal costs 1.0 (= |slack| / (1 - gamma)): without it quitting at once
    # beats a random walk's slack, and PPO collapsed onto STOP on ppo_nav seeds 4, 7, 9 by 30k
    # steps (agents/src/prior.rs, src/collapse.rs).
    reward: {failed_stop_penalty: 1.0}
    # The local model's labels: q̂ and r̂ of walking to points 0.5, 1 and 2 m away in 8
    # directions (agent.local_range is the farthest).
    target_rings: [0.5, 1.0, 2.0]
agent:
  name: hwm
  encoder: {backbone: small_cnn, hidden: 128}
  # The initial policy's STOP, forward, left, right. With STOP at 0.02 early episodes ended by
  # STOP after ~50 steps, paying the penalty anyway, so stopping at once looked best: ppo_nav
  # dipped to episodes of 1-8 steps around 40k on 6 of seeds 0-9, single_wm on 7. At 0.005 they
  # last ~200 steps and no ppo_nav seed dips (docs/measurements-2026-12.md, collapse check).
  action_prior: [0.005, 0.345, 0.325, 0.325]
  # The low level's forward logit minus 2 × σ(r̂) of the local model's probe ahead (the paper's
  # low-level motion "modulated by the predicted local risk"). Validation split, seeds 0-1, with
  # λ4 = 0 both: SR static 0.853 / mild 0.847 / dense 0.730 against 0.782 / 0.798 / 0.692
  # without, CR mild 0.133 / dense 0.195 against 0.170 / 0.247 (configs/experiments/hwm_dev.yaml).
  risk_shield: 2.0
# λ4 = 0: with this project's L_cons (agents/src/hwm/consistency.rs; the paper gives no form)
# at 0.1 the low level turned in place towards sub-goals: test dense SR 0.530 ± 0.100 over 3
# seeds against 0.795 at λ4 = 0 (world version 1, docs/measurements-2026-12.md).
# configs/ablations/with_cons.yaml puts it back.
loss_weights: {sem: 0.1, reach: 0.5, risk: 0.5, cons: 0.0, latent: 0.1}
# No entropy bonus on the high level: at the shared ent_coef 0.03 its entropy over up to 23
# candidates stayed at 1.0-1.9 nats, and its validation dense SR was 0.25 against 0.46 without
# (configs/experiments/hwm_dev.yaml, docs/measurements-2026-12.md). Configs for agents without
# a high level drop the key (`trainer: {head_ent_coef: null}`).
# The low level's entropy bonus falls linearly to 0 over training: greedy, a constant bonus
# left policies that cycle left-right in place where training sampled (table1's hwm seed 0 on
# 29 of 100 static validation episodes). Validation split, seeds 0-1, 200 episodes per preset:
# SR static 0.850 / mild 0.863 / dense 0.735 against 0.853 / 0.848 / 0.730 with the constant
# bonus, CR mild 0.100 / dense 0.150 against 0.133 / 0.195, lower on both seeds
# (configs/experiments/hwm_dev.yaml). ppo_e2e keeps the constant bonus (configs/ppo_nav.yaml).
trainer: {head_ent_coef: {high: 0.0}, ent_schedule: linear}
