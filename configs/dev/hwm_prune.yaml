# hwm_high_ent0.yaml with agent.prune_candidates: without it, 87-90% of high_ent0's decisions
# were the blocked trigger re-picking the blocked goal (docs/measurements-2026-12.md, "The high
# level's entropy bonus"). A tuning variant, chosen on the validation split.
include: hwm_high_ent0.yaml
agent: {prune_candidates: true}
