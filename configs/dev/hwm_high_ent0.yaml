# hwm with no entropy bonus on the high-level head. With the trainer's ent_coef 0.03 on every
# head, the high level's entropy over up to 23 candidates stayed at 1.0-1.9 nats through the
# dense stage (table1 hwm seed 0): its semi-Markov advantages are few and the bonus outweighs
# them. A tuning variant, chosen on the validation split (configs/experiments/hwm_dev.yaml);
# hwm_nav.yaml has it since, so this file now resolves to the same config.
include: ../hwm_nav.yaml
trainer: {head_ent_coef: {high: 0.0}, ent_schedule: constant}  # constant: as it ran
