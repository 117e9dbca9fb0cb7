"""Stable-Baselines3 as an outside user: its env checker, and a short PPO run with
``MultiInputPolicy`` on the static preset whose success rate comes from the env's metrics.
Skipped where SB3 is not installed (it pulls torch; CI's venv leaves it out)."""

import numpy as np
import pytest

sb3 = pytest.importorskip(
    "stable_baselines3",
    reason="stable-baselines3 is not installed (pip install stable-baselines3 to run these)")

import gymnasium as gym  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

import hwmrl  # noqa: E402

# One torch thread: two spin against each other on a busy 2-core machine (40x slower).
torch = pytest.importorskip("torch")
torch.set_num_threads(1)

# NatureCNN, SB3's image extractor, needs at least 36x36 images.
SB3_SMALL = {"resolution": 36, "depth_dtype": "float32", "max_steps": 100}


def test_sb3_check_env():
    check_env(hwmrl.NavEnv(**SB3_SMALL), warn=True)


def test_short_ppo_run_reports_success_rate():
    venv = make_vec_env("hwmrl/Nav-Static-v0", n_envs=2, seed=0, env_kwargs=SB3_SMALL)
    model = sb3.PPO("MultiInputPolicy", venv, n_steps=256, batch_size=128, n_epochs=2, seed=0,
                    device="cpu")
    model.learn(total_timesteps=2048)
    successes = list(model.ep_success_buffer)  # from info["is_success"]
    assert len(successes) > 0 and all(s in (0.0, 1.0, True, False) for s in successes)
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (2,) and np.all((0 <= actions) & (actions < 4))
    assert gym.spaces.Discrete(4).contains(int(actions[0]))
