# rl-zoo's tuned PPO hyper-parameters for CartPole-v1 (rl-baselines3-zoo, hyperparams/ppo.yml).
trainer:
  total_steps: 100000
  n_steps: 32
  batch_size: 256
  n_epochs: 20
  gamma: 0.98
  gae_lambda: 0.8
  learning_rate: 0.001
  lr_schedule: linear
  clip_range: 0.2
  clip_schedule: linear
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  checkpoint_every: 100
