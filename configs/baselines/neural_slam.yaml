# Active Neural SLAM's structure for PointNav (agents/src/neural_slam): hwm_nav.yaml with the
# agent changed. The mapper's label is the env's egocentric ground-truth patch, 2.4 m ahead and
# across in 0.1 m cells; hwm's target labels are not read. Its one auxiliary loss, `map`, takes
# the default weight 1.
include: ../hwm_nav.yaml
env: {nav: {target_rings: [], local_map: {cells: 24, cell: 0.1}}}
agent:
  name: neural_slam
  encoder: {backbone: small_cnn, hidden: 128}
  action_prior: [0.005, 0.345, 0.325, 0.325]
  risk_shield: null  # hwm's: it reads hwm's local model
  map: {cell: 0.1, margin: 4.0, unknown_cost: 1.5, clearance: 0.05, soft_band: 0.15}
  mapper_hidden: 256
  global_every: 25
  global_cells: 12
  global_cell: 0.4
  long_term_distance: 2.0
  goal_prior: 0.6
loss_weights: null
# The global policy decides once per 25 steps and its choices' effects show late: at the shared
# ent_coef (0.03) its entropy rose from 1.51 to 2.0 (uniform over 9: 2.20) within 200k steps,
# undoing the bias to the goal. Its own coefficient is 0; the local policy keeps 0.03, constant
# (hwm_nav.yaml's falling bonus was chosen for hwm alone).
trainer: {head_ent_coef: {high: null, global: 0.0}, ent_schedule: constant}
