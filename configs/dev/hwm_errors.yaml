# hwm_nav.yaml with eq. 8 as the paper writes it: α moves with the risk prediction's error
# |r̂ − y^r| and β with the feasibility prediction's |q̂ − y^f|, each at its own rate (the
# defaults η_α = η_β = 0.02). hwm_nav.yaml adapts both from the local model's latent surprise.
# Issue 15 asks for the two compared on three seeds and the better made the default; chosen on
# the validation split (configs/experiments/hwm_dev.yaml).
include: ../hwm_nav.yaml
agent: {adapt: errors}
# As it ran: with hwm_nav.yaml's entropy bonus before it fell to 0 over training.
trainer: {ent_schedule: constant}
