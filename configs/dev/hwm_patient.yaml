# hwm_nav.yaml with the risk block made patient: FORWARD masked where σ(r̂) straight ahead
# exceeds 0.95, for at most 12 steps in a row (then the low level may walk on, its shield still
# on). Without patience a pedestrian beside the robot makes r̂ high in every direction and the
# block holds the robot for hundreds of steps (the `block` arm's time-outs). Applied at
# evaluation alone to table2's checkpoints on the validation split, it kept their dense SR
# within 0.01 and cut their CR by more than half (docs/measurements-2026-12.md). Here it is
# trained with, at act time and (stored) in the update.
include: ../hwm_nav.yaml
agent: {risk_block: 0.95, risk_patience: 12}
