# hwm_nav.yaml with a prior towards the goal node: +3 on the goal's score S before the high
# level's softmax (agent.goal_bias), so the untrained high level picks the goal about half the
# time among 23 candidates instead of 1 in 23. Trained without it, table1's hwm seed 0 picks
# the goal in 3 of 1,475 validation decisions and a frontier about a metre away in 1,412,
# while table2's no_global ablation (its sub-goal is always the goal) has dense SR 0.780 / CR
# 0.155 over seeds 0-1 against the full model's 0.759 / 0.234 over five. Raised to 2 at
# evaluation alone it changes nothing (0.719 / 0.189 against 0.733 / 0.194 on validation):
# the high level must learn with it. It did not help: seeds 0-1 trained with it reached dense
# SR 0.670 / CR 0.290 and 0.450 / 0.120 on validation, against 0.745 / 0.165 and 0.725 / 0.135.
include: ../hwm_nav.yaml
agent: {goal_bias: 3.0}
