"""The Python env's trajectories equal the Rust env's (``_hwmrl.reference_trajectory``: NavEnv
stepped through the Rust ``Env`` trait, its buffers dumped as JSON) for the same seed and
actions: observations, rewards, flags, labels and episode metrics, across episode ends."""

import json

import numpy as np
import pytest

import hwmrl
from hwmrl import _hwmrl
from hwmrl._source import set_args
from conftest import SMALL, actions_with_ends


def reference(seed, actions, overrides):
    text = _hwmrl.reference_trajectory("preset", "dense", set_args(overrides), seed,
                                       [int(a) for a in actions])
    return json.loads(text)


def python_trajectory(seed, actions, overrides):
    """The same loop through the gymnasium API, flattened as the reference is."""
    env = hwmrl.NavEnv(preset="dense", **overrides)
    flat = lambda d: {k: np.asarray(v).ravel().tolist() for k, v in d.items()}
    obs, _ = env.reset(seed=seed)
    events = [{"reset": flat(obs)}]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        labels = {k: v for k, v in info.items() if k not in ("metrics", "is_success")}
        events.append({"step": {
            "obs": flat(obs), "reward": reward, "terminated": terminated,
            "truncated": truncated, "info": flat(labels), "metrics": info.get("metrics"),
        }})
        if terminated or truncated:
            obs, _ = env.reset()
            events.append({"reset": flat(obs)})
    return events


@pytest.mark.parametrize("seed", [0, 11])
def test_trajectories_equal_the_rust_envs(seed):
    actions = actions_with_ends(np.random.default_rng(seed), 300)
    ours = python_trajectory(seed, actions, SMALL)
    theirs = reference(seed, actions, SMALL)
    ends = [e["step"] for e in theirs if "step" in e and e["step"]["metrics"] is not None]
    assert any(e["terminated"] for e in ends) and any(e["truncated"] for e in ends)
    assert len(ours) == len(theirs)
    for k, (a, b) in enumerate(zip(ours, theirs)):
        assert a == b, f"event {k} differs"


def test_the_comparison_sees_a_different_seed():
    actions = actions_with_ends(np.random.default_rng(0), 20)
    assert python_trajectory(0, actions, SMALL) != reference(1, actions, SMALL)
