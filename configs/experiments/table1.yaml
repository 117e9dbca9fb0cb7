# The paper's Table 1, Fig. 2 and Fig. 3: every method on both scene families (apartment for
# the paper's iGibson, hm3d for its HM3D), 5 seeds, the paper's numbers beside ours on the dense
# ("dynamic") test scenes. hwm is the reference of Welch's tests.
#
#   hwmrl experiment run configs/experiments/table1.yaml [--only 'hwm/*'] [--jobs 2]
#   hwmrl experiment report configs/experiments/table1.yaml   # docs/results/table1.md

methods:
  - name: hwm
    config: configs/hwm_nav.yaml
    paper:
      apartment: {sr: {mean: 0.752, sd: 0.023}, spl: {mean: 0.558, sd: 0.025}, cr: {mean: 0.197, sd: 0.026}}
      hm3d: {sr: {mean: 0.699, sd: 0.029}, spl: {mean: 0.507, sd: 0.028}, cr: {mean: 0.244, sd: 0.030}}
  - name: ppo_e2e
    config: configs/ppo_nav.yaml
    paper:
      apartment: {sr: {mean: 0.631, sd: 0.031}, spl: {mean: 0.451, sd: 0.026}, cr: {mean: 0.309, sd: 0.036}}
      hm3d: {sr: {mean: 0.589, sd: 0.038}, spl: {mean: 0.412, sd: 0.031}, cr: {mean: 0.334, sd: 0.041}}
  - name: single_wm
    config: configs/baselines/single_wm.yaml
    paper:
      apartment: {sr: {mean: 0.724, sd: 0.026}, spl: {mean: 0.552, sd: 0.024}, cr: {mean: 0.226, sd: 0.027}}
      hm3d: {sr: {mean: 0.681, sd: 0.030}, spl: {mean: 0.511, sd: 0.027}, cr: {mean: 0.263, sd: 0.031}}
  - name: semantic_map_astar
    config: configs/baselines/semantic_map_astar.yaml
    paper:
      apartment: {sr: {mean: 0.674, sd: 0.027}, spl: {mean: 0.502, sd: 0.029}, cr: {mean: 0.274, sd: 0.032}}
      hm3d: {sr: {mean: 0.636, sd: 0.035}, spl: {mean: 0.468, sd: 0.030}, cr: {mean: 0.298, sd: 0.036}}
  - name: neural_slam
    config: configs/baselines/neural_slam.yaml
    paper:
      apartment: {sr: {mean: 0.701, sd: 0.024}, spl: {mean: 0.536, sd: 0.021}, cr: {mean: 0.247, sd: 0.028}}
      hm3d: {sr: {mean: 0.663, sd: 0.032}, spl: {mean: 0.502, sd: 0.029}, cr: {mean: 0.279, sd: 0.033}}
reference: hwm
seeds: [0, 1, 2, 3, 4]
# Validation SR during training (Fig. 2): 100 greedy validation-split episodes of the dense
# preset (the headline) and of the current curriculum stage every 150k env steps.
set: {validation.every_steps: 150000, validation.episodes: 100}
families:
  apartment: {}
  hm3d: {}
eval:
  split: test
  scenarios: [static, mild, dense]
  episodes: 200
  policy: greedy
  seed: 1000
  headline: dense
  sweep: {scenario: dense, counts: [0, 2, 4, 6, 8, 10, 12, 14, 16], episodes: 50}
