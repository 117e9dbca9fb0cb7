# PPO for navigation on the CPU preset: 16 envs x 64 steps per update, recurrent minibatches
# of 16-step chunks, DD-PPO-like coefficients (2 epochs, lr 2.5e-4). One epoch at lr 4e-4 trains
# hwm 1.55x faster and as well, but collapses ppo_e2e onto STOP within 30k steps (entropy 0 by
# 50k, seed 0), so the shared trainer keeps 2 epochs.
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
  keep_checkpoints: 3
  stats_window: 100
