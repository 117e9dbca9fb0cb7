# The single-level world model baseline: hwm_nav.yaml with only the agent changed. One GRU state
# over all inputs carries the auxiliary predictions hwm splits between its two world models,
# under hwm's loss weights (sem, reach, risk, latent, inherited); it has no sub-goals for L_cons
# to tie the actions to, so that weight is dropped.
include: ../hwm_nav.yaml
# Only hwm's local model reads the target labels; computing them costs env time.
env: {nav: {target_rings: []}}
agent:
  name: single_wm
  encoder: {backbone: small_cnn, hidden: 128}
  risk_shield: null  # hwm's: it reads hwm's local model
loss_weights: {cons: null}
# hwm_nav.yaml's head_ent_coef is for the high level, its falling entropy bonus chosen for
# hwm alone on the validation split.
trainer: {head_ent_coef: null, ent_schedule: constant}
