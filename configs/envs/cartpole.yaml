env:
  id: CartPole-v1
  num_envs: 8
  threads: 1          # CartPole steps in ~100 ns: worker threads would cost more than they save
