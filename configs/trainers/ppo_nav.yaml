# PPO for navigation on the CPU preset: 16 envs x 64 steps per update, recurrent minibatches
# of 16-step chunks, one epoch (1.55x the env steps per hour of two, and hwm learns as well per
# minute). STOP ends an episode, so early on stopping at once beats a random walk's slack
# penalty: with ent_coef 0.01 one epoch collapses ppo_e2e onto STOP within 30k steps (entropy 0
# by 50k, seed 0, at lr 2.5e-4 and 4e-4); at 0.03 it dips and recovers by 45k.
trainer:
  total_steps: 3000000
  n_steps: 64
  batch_size: 256
  n_epochs: 1
  seq_len: 16
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0004
  lr_schedule: constant
  clip_range: 0.2
  clip_schedule: constant
  ent_coef: 0.03
  vf_coef: 0.5
  max_grad_norm: 0.5
  checkpoint_every: 20
  keep_checkpoints: 3
  stats_window: 100
