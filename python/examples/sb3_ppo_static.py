"""Train Stable-Baselines3 PPO on ``hwmrl/Nav-Static-v0`` at 32x32 and report the success rate
from the env's own episode metrics (``info["metrics"]["success"]``), on held-out test scenes.

    pip install stable-baselines3          # pulls torch
    python python/examples/sb3_ppo_static.py --steps 150000 --minutes 12

Training stops at ``--steps`` env steps or after ``--minutes`` of wall time, whichever comes first.

SB3's NatureCNN needs images of at least 36x36, so a smaller CNN reads RGB-D here (RGB arrives
scaled to [0, 1] by SB3, depth in metres is scaled by its range), beside the vector fields.
"""

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

import hwmrl

# The reward ppo_nav.yaml trains on: a STOP away from the goal costs 1.0, without which PPO
# (SB3's as well as ours) learns to stop at once.
ENV = {"resolution": 32, "depth_dtype": "float32", "reward__failed_stop_penalty": 1.0}


class NavExtractor(BaseFeaturesExtractor):
    """A three-layer CNN over RGB-D and the vector fields flattened beside it."""

    def __init__(self, space: gym.spaces.Dict, features_dim: int = 256):
        super().__init__(space, features_dim)
        self.depth_max = float(space["depth"].high.max())
        self.vectors = [k for k in space.spaces if k not in ("rgb", "depth")]
        h, w = space["rgb"].shape[1:]
        self.cnn = nn.Sequential(
            nn.Conv2d(4, 32, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(32, 64, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=2, padding=1), nn.ReLU(), nn.Flatten())
        cnn_out = 64 * ((h + 7) // 8) * ((w + 7) // 8)
        vec_in = sum(int(np.prod(space[k].shape)) for k in self.vectors)
        self.head = nn.Sequential(nn.Linear(cnn_out + vec_in, features_dim), nn.ReLU())

    def forward(self, obs):
        image = torch.cat([obs["rgb"], obs["depth"] / self.depth_max], dim=1)
        vectors = [obs[k].flatten(1) for k in self.vectors]
        return self.head(torch.cat([self.cnn(image), *vectors], dim=1))


class WallClock(BaseCallback):
    """Stops training after ``seconds`` of wall time."""

    def __init__(self, seconds: float):
        super().__init__()
        self.deadline = time.time() + seconds

    def _on_step(self) -> bool:
        return time.time() < self.deadline


def evaluate(model, episodes: int, seed: int) -> dict:
    """Greedy episodes on the test split; the means of the env's metrics."""
    env = gym.make("hwmrl/Nav-Static-v0", split="test", **ENV)
    metrics = []
    obs, _ = env.reset(seed=seed)
    while len(metrics) < episodes:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(int(action))
        if terminated or truncated:
            metrics.append(info["metrics"])
            obs, _ = env.reset()
    return {k: float(np.mean([m[k] for m in metrics])) for k in metrics[0]}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=150_000)
    p.add_argument("--minutes", type=float, default=12.0)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    # One thread: on a busy 2-core machine, OpenMP threads spin against each other (a policy
    # forward pass of 8 observations took 119 ms with 2 threads, 3 ms with 1).
    torch.set_num_threads(1)
    venv = make_vec_env("hwmrl/Nav-Static-v0", n_envs=a.envs, seed=a.seed, env_kwargs=ENV)
    model = PPO("MultiInputPolicy", venv, n_steps=128, batch_size=256, n_epochs=4,
                learning_rate=2.5e-4, ent_coef=0.01, clip_range=0.2, seed=a.seed, device="cpu",
                policy_kwargs={"features_extractor_class": NavExtractor}, verbose=0)
    start = time.time()
    model.learn(total_timesteps=a.steps, callback=WallClock(60 * a.minutes))
    train_s, steps = time.time() - start, model.num_timesteps
    train_sr = float(np.mean(model.ep_success_buffer)) if model.ep_success_buffer else float("nan")
    result = evaluate(model, a.episodes, seed=1_000 + a.seed)
    print(f"PPO (SB3) on hwmrl/Nav-Static-v0 at 32x32: {steps} env steps in {train_s / 60:.1f} min "
          f"({steps / train_s:.0f} steps/s); SR over the last 100 training episodes "
          f"{train_sr:.3f}")
    print(f"test split, {a.episodes} greedy episodes: SR {result['success']:.3f}, "
          f"SPL {result['spl']:.3f}, collision {result['collision']:.3f}")


if __name__ == "__main__":
    main()
