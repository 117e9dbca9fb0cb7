# hwm_nav.yaml with the high level's value head reading the encoder's state detached, so only
# the low level's PPO terms and the auxiliary losses shape the encoder. The no_global ablation,
# which has no high level, beats the full model on table2's seeds 0-1 (dense SR 0.780 / CR
# 0.155 against 0.759 / 0.234), and steering the full model's high level to the goal (goal3)
# did worse: this arm asks whether the high level's value loss is what harms the encoder.
include: ../hwm_nav.yaml
agent: {high_detach: true}
