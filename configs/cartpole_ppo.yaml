# PPO on CartPole-v1 with rl-zoo's hyper-parameters and SB3's MlpPolicy (64-64 tanh).
include: [envs/cartpole.yaml, trainers/ppo_cartpole_zoo.yaml]
seed: 0
agent:
  name: mlp
  hidden: [64, 64]
  activation: tanh
