# The pipeline end to end in seconds, for CI: hwm and ppo_e2e for two tiny updates (2 envs x 16
# steps at 32x32) on both scene families, one seed, a few short test episodes per scenario and
# sweep count. Its numbers mean nothing; `tests/experiment.rs` runs it.
#
#   hwmrl experiment run configs/experiments/smoke.yaml && hwmrl experiment report configs/experiments/smoke.yaml
methods:
  - name: hwm
    config: configs/hwm_nav.yaml
    paper:
      apartment: {sr: {mean: 0.752, sd: 0.023}, spl: {mean: 0.558, sd: 0.025}, cr: {mean: 0.197, sd: 0.026}}
  - name: ppo_e2e
    config: configs/ppo_nav.yaml
reference: hwm
seeds: [0]
set:
  env.num_envs: 2
  env.threads: 1
  env.nav.max_steps: 30
  trainer.n_steps: 16
  trainer.batch_size: 32
  trainer.total_steps: 64
  trainer.checkpoint_every: 1
  logging.tensorboard: false
  logging.progress: lines
families:
  apartment: {}
  hm3d: {}
eval:
  split: test
  scenarios: [static, dense]
  episodes: 2
  policy: greedy
  seed: 1000
  headline: dense
  sweep: {scenario: dense, counts: [0, 8, 16], episodes: 2}
