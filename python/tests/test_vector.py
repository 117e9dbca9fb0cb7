"""``NavVectorEnv`` (the Rust VecEnv) equals gymnasium's own ``SyncVectorEnv`` over N single
``NavEnv``s in ``SAME_STEP`` autoreset mode: observations, rewards, flags, labels, final
observations and final infos, step by step."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import hwmrl
from conftest import SMALL, actions_with_ends

N = 4


def singles(seed):
    env = SyncVectorEnv([lambda: hwmrl.NavEnv(preset="mild", **SMALL) for _ in range(N)],
                        autoreset_mode=AutoresetMode.SAME_STEP)
    obs, _ = env.reset(seed=[hwmrl.env_seed(seed, i) for i in range(N)])
    return env, obs


def assert_same(ours, theirs, path="", mask=None):
    """Equal where gymnasium's masks say a value is there; a key gymnasium leaves out must have
    an all-False mask on our side."""
    if isinstance(theirs, dict):
        for key, value in theirs.items():
            if key.startswith("_"):
                np.testing.assert_array_equal(ours[key], value, err_msg=f"{path}{key}")
                continue
            assert key in ours, f"{path}{key} missing"
            assert_same(ours[key], value, f"{path}{key}.", theirs.get(f"_{key}", mask))
        for key in ours:
            if key.startswith("_") and key not in theirs:
                assert not ours[key].any(), f"{path}{key} set where gymnasium has nothing"
        return
    if theirs.dtype == object:
        for i in np.flatnonzero(mask):
            assert_same(ours[i], theirs[i], f"{path}{i}.")
        return
    assert ours.dtype == theirs.dtype and ours.shape == theirs.shape, path
    rows = slice(None) if mask is None else mask
    np.testing.assert_array_equal(ours[rows], theirs[rows], err_msg=path)


@pytest.mark.parametrize("threads", [1, 2])
def test_vector_env_equals_n_single_envs(threads):
    seed = 7
    ours = hwmrl.NavVectorEnv(preset="mild", num_envs=N, threads=threads, **SMALL)
    assert ours.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert ours.threads == threads
    theirs, their_obs = singles(seed)
    our_obs, _ = ours.reset(seed=seed)
    assert_same(our_obs, their_obs)
    rng = np.random.default_rng(seed)
    ended = 0
    for step in range(120):
        actions = actions_with_ends(rng, N)
        a, b = ours.step(actions), theirs.step(actions)
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"step {step} item {k}: ")
        ended += int((b[2] | b[3]).sum())
    assert ended >= 10


def test_seed_list_and_none_continue_each_env():
    ours = hwmrl.NavVectorEnv(preset="mild", num_envs=N, **SMALL)
    theirs, _ = singles(0)
    seeds = [5, None, 9, 10]
    ours.reset(seed=[5, 6, 7, 8])
    theirs.reset(seed=[5, 6, 7, 8])
    assert_same(ours.reset(seed=seeds)[0], theirs.reset(seed=seeds)[0])
    assert_same(ours.reset()[0], theirs.reset()[0])


def test_make_vec_and_the_batched_spaces():
    env = gym.make_vec("hwmrl/Nav-Static-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       **SMALL)
    assert env.num_envs == 3
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert obs["rgb"].shape == (3, 3, 16, 16)
    assert env.action_space == gym.spaces.MultiDiscrete([4, 4, 4])
    with pytest.raises(ValueError, match="one per env"):
        env.step([1, 1])
    env.close()
