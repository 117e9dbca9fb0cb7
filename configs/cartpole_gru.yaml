# A GRU agent on CartPole-v1 with the velocities hidden, so the policy must infer them from
# memory (rl-zoo's RecurrentPPO setting for CartPoleNoVel-v1, with a GRU instead of an LSTM).
include: [envs/cartpole.yaml, trainers/ppo_cartpole_zoo.yaml]
seed: 0
env:
  cartpole:
    mask_velocity: true
agent:
  name: gru
  embed: 64
  hidden: 64
