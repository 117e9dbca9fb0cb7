# hwm_nav.yaml with the low level reading the local model's GRU state too (not detached), so its
# PPO loss shapes the local model beside L_reach, L_risk and the latent loss. single_wm, whose
# policy reads the one state its auxiliary heads shape, has the highest validation dense SR of
# the agents (0.64-0.66 against 0.42-0.46 for hwm_nav.yaml); hwm's policy reads an encoder
# state that only L_sem shapes. Chosen on the validation split (configs/experiments/hwm_dev.yaml).
include: ../hwm_nav.yaml
agent: {low_reads_local_state: true}
# As it ran: with hwm_nav.yaml's entropy bonus before it fell to 0 over training.
trainer: {ent_schedule: constant}
