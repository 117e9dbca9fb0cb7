# hwm_nav.yaml with its entropy bonus falling linearly to 0 over training (trainer.ent_schedule).
# Greedy, table1's hwm seed 0 times out on 29 of 100 static validation episodes, each in a
# two-step left-right cycle in place, its sub-goal to the side or behind; pruning reached
# sub-goals at evaluation does not free it (SR 0.67 against 0.70), sampling does. A policy
# near-deterministic by the end of training takes greedily the actions it sampled there.
include: ../hwm_nav.yaml
trainer: {ent_schedule: linear}
