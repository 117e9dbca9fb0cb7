# hwm_nav.yaml with the risk block: FORWARD masked where σ(r̂) straight ahead exceeds 0.9, at
# act time and (stored) in the update. Applied at evaluation alone to table1's hwm seeds 0-4
# (validation split, 200 episodes), it moved dense from SR 0.733 / CR 0.194 to 0.624 / 0.021
# and mild from 0.823 / 0.112 to 0.774 / 0.015: the robot waits or turns where it walked into
# pedestrians. Trained with it, the policy can learn to turn away sooner and win back the SR;
# unlike the shield's offset (shield4), a mask cannot be learned around. It did not: seeds 0-1
# trained with it reached dense SR 0.515 / 0.475 (CR 0.000 / 0.075), below the block applied
# to policies trained without it.
include: ../hwm_nav.yaml
agent: {risk_block: 0.9}
