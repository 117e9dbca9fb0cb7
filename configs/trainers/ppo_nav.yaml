# PPO for navigation on the CPU preset: 16 envs x 64 steps per update, recurrent minibatches
# of 16-step chunks, DD-PPO-like coefficients.
trainer:
  total_steps: 2000000
  n_steps: 64
  batch_size: 256
  n_epochs: 2
  seq_len: 16
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.00025
  lr_schedule: constant
  clip_range: 0.2
  clip_schedule: constant
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  checkpoint_every: 20
  stats_window: 100
