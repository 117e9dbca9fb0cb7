# hwm_nav.yaml without the risk shield (λ4 = 0 as there): the arm the shield was compared
# with (configs/experiments/hwm_dev.yaml).
include: ../hwm_nav.yaml
agent: {risk_shield: 0.0}
# As it ran: with hwm_nav.yaml's entropy bonus before it fell to 0 over training.
trainer: {ent_schedule: constant}
