# ppo_nav.yaml with the entropy schedule of hwm_ent_linear.yaml, so that what the schedule does
# for greedy evaluation is not credited to the hierarchy.
include: ../ppo_nav.yaml
trainer: {ent_schedule: linear}
