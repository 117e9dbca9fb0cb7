# Table 2, "w/o Safety Aggregation": the local model is trained as in the full model, but the
# high level ignores it: S = Q_h (no eq. 7), no blocked-sub-goal trigger, frontiers and graph
# edges without q̂. The low level still reads r̂ and q̂ (that is the low-level policy's input,
# eq. 2, not the aggregation), and so does the risk shield on its forward logit (the
# low-level modulation, not the aggregation).
include: ../hwm_nav.yaml
agent: {safety_aggregation: false}
