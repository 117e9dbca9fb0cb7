# hwm_nav.yaml with the risk shield at weight 4, trained with it. Raised at evaluation alone
# (table1's hwm seeds 0-4, validation split, 200 episodes) it moved dense from SR 0.733 / CR
# 0.194 to 0.695 / 0.137 and mild from 0.823 / 0.112 to 0.804 / 0.074: the local model
# predicts most contacts, and the shield is what turns that into avoiding them. Trained with
# it, the policy can learn to route around what the shield holds it back from.
include: ../hwm_nav.yaml
agent: {risk_shield: 4.0}
