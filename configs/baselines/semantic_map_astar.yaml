# The classical map-based baseline (semantic map + A*): hwm_nav.yaml with only the agent changed.
# The policy is a planner and does not train; its semantic head trains with `sem`, the one loss
# it has (weight 1, the default of a loss the config does not weigh).
# The navigation metrics do not depend on training (the planner reads occupancy only, not the
# head's labels), so 3M env steps would only train the head longer at ~200 env-steps/s
# (4-5 h); 200k steps give it about 200 updates, and each experiment cell is then its
# evaluation plus a short run.
include: ../hwm_nav.yaml
# Only hwm's local model reads the target labels; computing them costs env time.
env: {nav: {target_rings: []}}
agent:
  name: semantic_map_astar
  encoder: null       # hwm's, which this agent has not
  action_prior: null  # the same: a planner has no policy layer
  risk_shield: null   # hwm's: it reads hwm's local model
  map: {cell: 0.1, margin: 4.0, unknown_cost: 1.5, clearance: 0.05, soft_band: 0.15}
  head_hidden: 64
loss_weights: null
# hwm_nav.yaml's head_ent_coef is for the high level, its falling entropy bonus chosen for
# hwm alone on the validation split.
trainer: {total_steps: 200000, head_ent_coef: null, ent_schedule: constant}
