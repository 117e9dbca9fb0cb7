# configs/hwm_nav.yaml before its entropy bonus fell to 0 over training (what the hwm_dev arm
# `cons0_shield` and table1's hwm cells ran): the constant bonus, the arm ent_linear is against.
include: ../hwm_nav.yaml
trainer: {ent_schedule: constant}
