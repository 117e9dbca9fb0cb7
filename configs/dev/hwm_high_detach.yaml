# hwm_nav.yaml with the high level's value head reading the encoder's state detached, so only
# the low level's PPO terms and the auxiliary losses shape the encoder. The no_global ablation,
# which has no high level, beats the full model on table2's seeds 0-1 (dense SR 0.780 / CR
# 0.155 against 0.759 / 0.234), and steering the full model's high level to the goal (goal3)
# did worse: this arm asks whether the high level's value loss is what harms the encoder.
# It is not: on the validation split (where no_global is not ahead either, dense SR 0.710
# against 0.735 on seeds 0-1) seeds 0-1 reached dense SR 0.585 and 0.715, CR 0.165 and 0.360,
# against 0.745 / 0.165 and 0.725 / 0.135 without. Not adopted.
include: ../hwm_nav.yaml
agent: {high_detach: true}
