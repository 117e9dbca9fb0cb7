# Table 2's consistency row, turned around: λ4 = 0.1 with this project's L_cons
# (agents/src/hwm/consistency.rs), everything else as the full model. The paper's full model
# trains with it (eq. 9) and its "w/o Hierarchical Consistency Loss" row without; ours drops it
# because it cost SR (configs/hwm_nav.yaml), so here the full model is the row without and this
# one the row with.
include: ../hwm_nav.yaml
loss_weights: {cons: 0.1}
