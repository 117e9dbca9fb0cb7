# The privileged oracle, the upper bound of each preset (not in the paper, not trained):
# hwm_nav.yaml with the agent changed and the env's privileged observations on (true occupancy,
# pedestrians' positions and velocities), which only this config turns on. Evaluate it with
#   hwmrl eval --config configs/baselines/oracle.yaml --split test --scenario dense --episodes 1000
include: ../hwm_nav.yaml
env:
  nav:
    observations: {privileged: true}
    target_rings: []  # only hwm's local model reads the target labels
agent:
  name: oracle
  encoder: null       # hwm's, which this agent has not
  action_prior: null  # the same: a planner has no policy layer
  risk_shield: null   # hwm's: it reads hwm's local model
  horizon: 4
  margin: 0.1
  ped_range: 3.0
loss_weights: null
# hwm_nav.yaml's head_ent_coef is for the high level, its falling entropy bonus chosen for
# hwm alone on the validation split.
trainer: {head_ent_coef: null, ent_schedule: constant}
