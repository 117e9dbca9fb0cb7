"""gymnasium's own checker, on the env as built directly and through the registry."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hwmrl
from conftest import SMALL


@pytest.mark.parametrize("depth_dtype", ["uint16", "float32"])
def test_gymnasium_check_env(depth_dtype):
    env = hwmrl.NavEnv(depth_dtype=depth_dtype, render_mode="rgb_array", **SMALL)
    check_env(env)


@pytest.mark.parametrize("preset", hwmrl.presets())
def test_registered_ids_build_their_preset(preset):
    env = gym.make(hwmrl.env_id(preset), **SMALL)
    assert f"preset: {preset}" in hwmrl.resolved_config(preset=preset)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert {"rgb", "depth", "pose", "prev_action", "goal", "alert", "obstacles"} <= set(obs)
    assert obs["rgb"].shape == (3, 16, 16) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (1, 16, 16) and obs["depth"].dtype == np.uint16
    env.close()


def test_float_depth_is_the_decoded_u16_depth():
    raw = hwmrl.NavEnv(**SMALL)
    metres = hwmrl.NavEnv(depth_dtype="float32", **SMALL)
    d16, d32 = raw.reset(seed=5)[0]["depth"], metres.reset(seed=5)[0]["depth"]
    assert d32.dtype == np.float32
    lo, hi = metres.observation_space["depth"].low.min(), metres.observation_space["depth"].high.max()
    np.testing.assert_allclose(d32, lo + d16.astype(np.float32) / 65535 * (hi - lo), rtol=1e-6)
    assert 0.5 < d32.mean() < hi


def test_render_is_the_top_down_map():
    env = hwmrl.NavEnv(render_mode="rgb_array", **SMALL)
    env.reset(seed=1)
    before = env.render()
    assert before.ndim == 3 and before.shape[2] == 3 and before.dtype == np.uint8
    assert before.shape[0] > 50 and len(np.unique(before.reshape(-1, 3), axis=0)) > 5
    for _ in range(5):
        env.step(1)
    assert not np.array_equal(before, env.render())  # the robot and its path moved
    assert hwmrl.NavEnv(**SMALL).render() is None  # no render_mode, as gymnasium


def test_observation_toggles_and_new_fields_come_from_the_rust_space():
    env = hwmrl.NavEnv(observations={"rgb": False, "depth": True, "obstacles": False}, **SMALL)
    assert "rgb" not in env.observation_space.spaces
    assert "obstacles" not in env.observation_space.spaces
    labels = {name for name, *_ in env.info_fields}
    env.reset(seed=0)
    _, _, _, _, info = env.step(1)
    assert labels <= set(info) and "semantic" in labels


def test_misuse_raises_instead_of_panicking():
    env = hwmrl.NavEnv(**SMALL)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(4)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"x": 1})
    with pytest.raises(ValueError, match="depth_dtype"):
        hwmrl.NavEnv(depth_dtype="float64")
