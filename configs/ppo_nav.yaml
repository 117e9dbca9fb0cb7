# The end-to-end PPO baseline: hwm_nav.yaml with only the agent changed.
include: hwm_nav.yaml
# Only hwm's local model reads the target labels; computing them costs env time.
env: {nav: {target_rings: []}}
agent:
  name: ppo_e2e
  encoder: {backbone: small_cnn, hidden: 128}
  risk_shield: null  # hwm's: it reads hwm's local model
loss_weights: null
trainer: {head_ent_coef: null}  # hwm_nav.yaml's is for the high level
