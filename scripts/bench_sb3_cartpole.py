# Stable-Baselines3 on CartPole-v1 with the hyper-parameters of configs/cartpole_ppo.yaml, for
# comparing wall time on the same machine in the same session:
#   python3 -m venv /tmp/sb3 && /tmp/sb3/bin/pip install stable-baselines3==2.9.2
#   for s in 0 1 2; do /tmp/sb3/bin/python scripts/bench_sb3_cartpole.py $s; done
#   cargo run --release -- bench-train --config configs/cartpole_ppo.yaml --seeds 0,1,2
import sys, time
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
seed = int(sys.argv[1])
env = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
lin = lambda v: (lambda p: p * v)
model = PPO("MlpPolicy", env, n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=20,
            ent_coef=0.0, learning_rate=lin(1e-3), clip_range=lin(0.2), seed=seed, verbose=0, device="cpu")
t = time.time(); model.learn(100_000); wall = time.time() - t
mean, std = evaluate_policy(model, model.get_env(), n_eval_episodes=20, deterministic=True)
print(f"seed {seed} wall {wall:.2f} s return {mean:.1f} torch_threads {torch.get_num_threads()}")
