# The paper's Table 2: the full model and its ablations on the apartment family (the paper's
# iGibson), 5 seeds, the paper's numbers beside ours on the dense ("dynamic") test scenes.
#
#   hwmrl experiment run configs/experiments/table2.yaml [--jobs 2]
#   hwmrl experiment report configs/experiments/table2.yaml   # docs/results/table2.md
#
methods:
  # The same training and protocol as table1's hwm row: its cells serve both tables.
  - name: full
    config: configs/hwm_nav.yaml
    results_from: table1/hwm
    paper:
      apartment: {sr: {mean: 0.752, sd: 0.023}, spl: {mean: 0.558, sd: 0.025}, cr: {mean: 0.197, sd: 0.026}}
  - name: no_global
    config: configs/ablations/no_global.yaml
    paper: {apartment: {sr: {mean: 0.716, sd: 0.028}, spl: {mean: 0.521, sd: 0.027}, cr: {mean: 0.214, sd: 0.030}}}
  - name: no_local
    config: configs/ablations/no_local.yaml
    paper: {apartment: {sr: {mean: 0.709, sd: 0.030}, spl: {mean: 0.529, sd: 0.031}, cr: {mean: 0.249, sd: 0.033}}}
  - name: no_safety
    config: configs/ablations/no_safety.yaml
    paper: {apartment: {sr: {mean: 0.731, sd: 0.025}, spl: {mean: 0.540, sd: 0.026}, cr: {mean: 0.223, sd: 0.029}}}
  # The paper's "w/o Hierarchical Consistency Loss" (SR 0.738 ± 0.024, SPL 0.545 ± 0.025, CR
  # 0.211 ± 0.027) turned around: our full model trains without L_cons, this row with it.
  - name: with_cons
    config: configs/ablations/with_cons.yaml
reference: full
seeds: [0, 1, 2, 3, 4]
# Validation SR during training (Fig. 2): 100 greedy validation-split episodes of the dense
# preset (the headline) and of the current curriculum stage every 150k env steps.
set: {validation.every_steps: 150000, validation.episodes: 100}
families:
  apartment: {}
eval:
  split: test
  scenarios: [static, mild, dense]
  episodes: 200
  policy: greedy
  seed: 1000
  headline: dense
  sweep: {scenario: dense, counts: [0, 2, 4, 6, 8, 10, 12, 14, 16], episodes: 50}
