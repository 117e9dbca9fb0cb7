# Tuning hwm on the validation split (issue 15's "make it win"): each method is a variant of
# configs/hwm_nav.yaml under configs/dev/. Choices are made here; the test split is for
# table1 and table2 once a variant is chosen.
#
#   hwmrl experiment run configs/experiments/hwm_dev.yaml [--only 'goal_bias/*'] [--jobs 2]
#   hwmrl experiment report configs/experiments/hwm_dev.yaml   # docs/results/hwm_dev.md
#
methods:
  - name: high_ent0
    config: configs/dev/hwm_high_ent0.yaml
  - name: goal_bias
    config: configs/dev/hwm_goal_bias.yaml
  - name: prune
    config: configs/dev/hwm_prune.yaml
  # Eq. 8 from the predictions' errors, against hwm_nav.yaml's surprise (table1's hwm cells,
  # whose validation curves are the other arm): seeds 0-2 (`--only 'errors/*'`).
  - name: errors
    config: configs/dev/hwm_errors.yaml
  # The low level also reads the local model's state (`--only 'low_local/*'`).
  - name: low_local
    config: configs/dev/hwm_low_local.yaml
  # λ4 = 0 (then table2's no_cons ablation; in world version 1 its seed 0 on the test split
  # had dense SR 0.795 against the full model's 0.530 over 3 seeds), without the risk shield.
  - name: cons0
    config: configs/dev/hwm_cons0.yaml
  # cons0 with the risk shield at weight 2, trained with it: better than cons0 on seeds 0-1 and
  # then configs/hwm_nav.yaml itself, until ent_linear.
  - name: cons0_shield
    config: configs/dev/hwm_cons0_shield.yaml
  # cons0_shield with the STOP gate and the relative shield (`--only 'gate_rel/*'`).
  - name: gate_rel
    config: configs/dev/hwm_gate_rel.yaml
  # The end-to-end baseline on the same validation episodes, the arm every variant must beat.
  # Its training is table1's (same config, seed and `set`): copying a finished
  # runs/table1/ppo_e2e/apartment/seed-S to runs/hwm_dev/ppo_e2e/apartment/seed-S makes the
  # runner evaluate it here instead of training it again.
  - name: ppo_e2e
    config: configs/ppo_nav.yaml
  # ppo_e2e with the STOP gate (`--only 'ppo_gate/*'`).
  - name: ppo_gate
    config: configs/dev/ppo_gate.yaml
  # The entropy bonus falling linearly to 0 (`trainer.ent_schedule: linear`) on both agents:
  # greedy policies that loop in place where training sampled (`--only '*ent_linear/*'`).
  # Lower CR than cons0_shield on both seeds for the same SR: configs/hwm_nav.yaml since.
  - name: ent_linear
    config: configs/hwm_nav.yaml
  - name: ppo_ent_linear
    config: configs/dev/ppo_ent_linear.yaml
  # hwm_nav.yaml with the risk shield at weight 4 (`--only 'shield4/*'`). Seed 0 was worse than
  # ent_linear's on every preset (dense SR 0.740 / CR 0.250 against 0.745 / 0.165, mild 0.770 /
  # 0.225 against 0.850 / 0.115), walking 25% further: trained with it, the policy learns
  # around a fixed logit offset. Not run further.
  - name: shield4
    config: configs/dev/hwm_shield4.yaml
  # hwm_nav.yaml with FORWARD masked where σ(r̂ ahead) > 0.9 (`--only 'block/*'`). Trained with
  # it, seeds 0-1 lost SR everywhere (dense 0.515 and 0.475 against 0.745 and 0.725, mild 0.730
  # and 0.720 against 0.850 and 0.875) for dense CR 0.000 and 0.075: not adopted.
  - name: block
    config: configs/dev/hwm_block.yaml
  # hwm_nav.yaml with the goal node's score raised by 3 before the high level's softmax
  # (`--only 'goal3/*'`): the trained high level picks frontiers a metre away and almost never
  # the goal, and the no_global ablation, which always steers for the goal, does better.
  # Trained with it, seeds 0-1 pick the goal more (seed 0: 2,874 of 3,489 decisions) and do
  # worse: dense SR 0.670 / CR 0.290 and 0.450 / 0.120 (55% time-outs) against 0.745 / 0.165
  # and 0.725 / 0.135 without; mild 0.780 and 0.555 against 0.850 and 0.875. Not adopted.
  - name: goal3
    config: configs/dev/hwm_goal3.yaml
  # hwm_nav.yaml with the high level's value head reading the encoder's state detached
  # (`--only 'high_detach/*'`): does the high level's value loss harm the shared encoder? No:
  # seed 0 lost SR everywhere (dense 0.585 against 0.745, static 0.720 against 0.880), seed 1
  # kept its dense SR (0.715 against 0.725) at a dense CR of 0.360 against 0.135. Not adopted.
  - name: high_detach
    config: configs/dev/hwm_high_detach.yaml
  # The risk block with a patience of 12 steps, trained with (`--only 'patient/*'`). Seeds 0-1
  # lost SR on every preset (dense 0.615 and 0.655 against ent_linear's 0.745 and 0.725) for a
  # dense CR of 0.135 and 0.095 against 0.165 and 0.135: not adopted. The same filter applied at
  # evaluation to policies trained without it is the better trade-off
  # (docs/measurements-2026-12.md, "A patient risk block").
  - name: patient
    config: configs/dev/hwm_patient.yaml
reference: ppo_e2e
seeds: [0, 1, 2]
# The same validation curves as table1 and table2 (the full model's are in results/table1/hwm).
set: {validation.every_steps: 150000, validation.episodes: 100}
families:
  apartment: {}
eval:
  split: val
  scenarios: [static, mild, dense]
  episodes: 200
  policy: greedy
  seed: 1000
  headline: dense
  sweep: {counts: []}
