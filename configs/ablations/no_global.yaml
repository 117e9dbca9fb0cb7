# Table 2, "w/o Global Semantic Model": no topological graph, GAT or high-level head; the low
# level steers straight for the goal with the local model's predictions. The semantic head and
# L_cons (which ties the low level to a sub-goal) go with the graph.
include: ../hwm_nav.yaml
agent: {global_model: false}
loss_weights: {sem: null, cons: null}
trainer: {head_ent_coef: null}  # hwm_nav.yaml's is for the high level
