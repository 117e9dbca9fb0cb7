# The end-to-end PPO baseline: hwm_nav.yaml with only the agent changed.
include: hwm_nav.yaml
# Only hwm's local model reads the target labels; computing them costs env time.
env: {nav: {target_rings: []}}
agent:
  name: ppo_e2e
  encoder: {backbone: small_cnn, hidden: 128}
  risk_shield: null  # hwm's: it reads hwm's local model
loss_weights: null
# hwm_nav.yaml's head_ent_coef is for the high level. The constant entropy bonus: falling to 0
# (configs/dev/ppo_ent_linear.yaml) raised validation dense CR over seeds 0-1 to 0.242 from
# 0.148 for no SR (0.670 against 0.698).
trainer: {head_ent_coef: null, ent_schedule: constant}
