# λ4 = 0 (configs/ablations/no_cons.yaml) with the risk shield: the low level's forward logit
# lowered by 2 × σ(r̂ ahead), trained with it. In world version 2 every contact is a forward
# move; on no_cons seed 0's checkpoint (trained without the shield) a weight of 2 at evaluation
# only took validation dense CR from 0.185 to 0.085 at SR 0.725 → 0.680
# (docs/measurements-2026-12.md). Chosen on the validation split (configs/experiments/hwm_dev.yaml).
include: ../ablations/no_cons.yaml
agent: {risk_shield: 2.0}
