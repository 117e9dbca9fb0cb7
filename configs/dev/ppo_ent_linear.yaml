# ppo_nav.yaml with hwm_nav.yaml's entropy schedule (the ent_linear arm), so that what the
# schedule does for greedy evaluation is not credited to the hierarchy.
include: ../ppo_nav.yaml
trainer: {ent_schedule: linear}
