# hwm_nav.yaml with the low level's STOP gated by the goal sensor (no STOP beyond the success
# distance) and the relative risk shield (forward weighed against the safest probe). On the
# validation split cons0_shield's dense failures were mostly beside pedestrians: 21 of 49 a
# STOP 1.5-7 m from the goal with one within 0.5 m, ~9 a freeze with one waiting beside it.
include: ../hwm_nav.yaml
agent: {stop_gate: true, risk_shield_relative: true}
# As it ran: with hwm_nav.yaml's entropy bonus before it fell to 0 over training.
trainer: {ent_schedule: constant}
