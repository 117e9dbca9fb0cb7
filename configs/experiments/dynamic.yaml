# Issue 15's acceptance: hwm against the two flat baselines in the dynamic scenes, 1,000 greedy
# test episodes per preset (table1 uses 200), seeds 0-2. hwm_filter is hwm's trained runs
# evaluated with the risk filter chosen on the validation split (docs/measurements-2026-12.md,
# "A patient risk block"): FORWARD masked where the local model's σ(r̂) ahead exceeds 0.98, for
# at most 12 steps in a row. It is the reference of Welch's tests. hwm_filter_gate adds the STOP
# gate (no STOP beyond the success distance), which raises SR but keeps a robot that would
# have stopped in contact with a pedestrian there until the time limit. Training and validation are table1's (`set` below is the same), so a table1 run
# directory of the same method and seed can be copied to runs/dynamic/ and is evaluated without
# retraining.
#
#   hwmrl experiment run configs/experiments/dynamic.yaml [--only 'ppo_e2e/*'] [--jobs 2]
#   hwmrl experiment report configs/experiments/dynamic.yaml   # docs/results/dynamic.md
#
methods:
  - name: hwm
    config: configs/hwm_nav.yaml
  - name: hwm_filter
    config: configs/hwm_nav.yaml
    runs_from: hwm
    eval_set: {agent.risk_block: 0.98, agent.risk_patience: 12}
  - name: hwm_filter_gate
    config: configs/hwm_nav.yaml
    runs_from: hwm
    eval_set: {agent.risk_block: 0.98, agent.risk_patience: 12, agent.stop_gate: true}
  - name: ppo_e2e
    config: configs/ppo_nav.yaml
  # The STOP gate is an option of every agent: ppo_e2e's runs evaluated with it too.
  - name: ppo_e2e_gate
    config: configs/ppo_nav.yaml
    runs_from: ppo_e2e
    eval_set: {agent.stop_gate: true}
  - name: single_wm
    config: configs/baselines/single_wm.yaml
reference: hwm_filter
seeds: [0, 1, 2]
set: {validation.every_steps: 150000, validation.episodes: 100}
families:
  apartment: {}
eval:
  split: test
  scenarios: [mild, dense]
  episodes: 1000
  policy: greedy
  seed: 1000
  headline: dense
  sweep: {counts: []}
