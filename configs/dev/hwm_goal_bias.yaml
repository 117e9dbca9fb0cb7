# hwm_high_ent0.yaml and a goal-node prior: the goal's score gets +3 (agent.goal_bias), so the
# untrained high level picks the goal about half the time among 23 candidates rather than 1 in
# 23. The no_global ablation, whose sub-goal is always the goal, doubled hwm's validation dense
# SR (docs/results/table2.md). A tuning variant, chosen on the validation split.
include: hwm_high_ent0.yaml
agent: {goal_bias: 3.0}
