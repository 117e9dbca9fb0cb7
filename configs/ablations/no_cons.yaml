# Table 2, "w/o Hierarchical Consistency Loss": λ4 = 0, everything else as the full model.
include: ../hwm_nav.yaml
loss_weights: {cons: 0.0}
