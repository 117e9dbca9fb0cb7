# hwm_nav.yaml with the risk block made patient: FORWARD masked where σ(r̂) straight ahead
# exceeds 0.95, for at most 12 steps in a row (then the low level may walk on, its shield still
# on), trained with, at act time and (stored) in the update. Without patience a pedestrian
# beside the robot makes r̂ high in every direction and the block holds the robot for hundreds
# of steps. Applied at evaluation alone (with the STOP gate), it halves the validation CR of
# policies trained without it at no cost in SR (docs/measurements-2026-12.md). Trained with, as
# here, seeds 0-1 lost SR on every preset (dense 0.615 / 0.655 against ent_linear's 0.745 /
# 0.725; 0.205 of seed 0's dense episodes end with a STOP away from the goal) for a dense CR
# of 0.135 / 0.095 against 0.165 / 0.135: as with `block`, not adopted.
include: ../hwm_nav.yaml
agent: {risk_block: 0.95, risk_patience: 12}
