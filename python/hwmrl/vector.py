"""``NavVectorEnv``: the Rust ``VecEnv`` as a ``gymnasium.vector.VectorEnv``.

The Rust side steps every env on its worker threads and resets finished episodes in the same
step (gymnasium's ``SAME_STEP`` autoreset): the returned observation of such an env is the first
of its new episode, and ``info["final_obs"]`` / ``info["final_info"]`` hold the last observation
and the last step's info, laid out as ``gymnasium.vector.SyncVectorEnv`` lays them out for
``SAME_STEP``. Arrays are filled in Rust, one copy per field; Python touches only the envs
whose episode ended.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _hwmrl
from ._source import set_args, source
from .env import float_depth
from .spaces import dict_space


class NavVectorEnv(VectorEnv):
    """``num_envs`` navigation envs on ``threads`` Rust worker threads (default: the config's
    ``env.num_envs`` and ``env.threads``). ``config``, ``preset``, ``sets``, ``depth_dtype`` and
    ``overrides`` as for ``hwmrl.NavEnv``.

    ``reset(seed=s)`` seeds env ``i`` with ``hwmrl.env_seed(s, i)``, as the Rust trainer does;
    ``seed=[s0, s1, ...]`` seeds each env (``None`` entries continue that env's generator).

    ``info`` holds each label batched (``info["d_obs"]`` is ``[num_envs, 1]``) with its mask
    (``info["_d_obs"]``, False for envs reset in this step: their labels are in
    ``info["final_info"]``, together with ``metrics`` and ``is_success``).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, config: Any = None, *, preset: str | None = None,
                 num_envs: int | None = None, threads: int | None = None,
                 sets: Iterable[str] = (), depth_dtype: str = "uint16", **overrides: Any):
        sizes = {"num_envs": num_envs, "threads": threads}
        overrides.update({k: v for k, v in sizes.items() if v is not None})
        kind, value = source(config, preset)
        self._core = _hwmrl.VecCore(kind, value, set_args(overrides, sets), float_depth(depth_dtype))
        self.num_envs = self._core.num_envs()
        #: Worker threads of the Rust VecEnv.
        self.threads = self._core.threads()
        self.single_observation_space = dict_space(self._core.observation_fields())
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.single_action_space = spaces.Discrete(self._core.num_actions())
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.info_fields = self._core.info_fields()
        self._seeded = False

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        if options:
            raise ValueError(f"NavVectorEnv.reset takes no options, got {sorted(options)}")
        if isinstance(seed, (list, tuple)):
            obs = self._core.reset_each([None if s is None else int(s) for s in seed])
        else:
            super().reset(seed=seed)
            if seed is None and not self._seeded:
                seed = int(self.np_random.integers(2**63))
            if seed is None:
                obs = self._core.reset_each([None] * self.num_envs)
            else:
                obs = self._core.reset(int(seed))
        self._seeded = True
        return obs, {}

    def step(self, actions):
        actions = np.ascontiguousarray(actions, dtype=np.int64).ravel()
        obs, rewards, terminated, truncated, labels, finished = self._core.step(actions)
        done = terminated | truncated
        return obs, rewards, terminated, truncated, self._infos(labels, done, finished)

    def _infos(self, labels: dict[str, np.ndarray], done: np.ndarray, finished) -> dict[str, Any]:
        infos: dict[str, Any] = {}
        for name, values in labels.items():
            infos[name], infos[f"_{name}"] = values, ~done
        if not done.any():
            return infos
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in np.flatnonzero(done):
            final_obs[i] = self._core.final_obs(int(i))
        final_info: dict[str, Any] = {}
        for name, values in labels.items():
            final_info[name], final_info[f"_{name}"] = values, done.copy()
        metrics: dict[str, Any] = {}
        success = np.zeros(self.num_envs, dtype=bool)
        for i, values in finished:
            for name, v in values:
                if name not in metrics:
                    metrics[name] = np.zeros(self.num_envs)
                    metrics[f"_{name}"] = np.zeros(self.num_envs, dtype=bool)
                metrics[name][i], metrics[f"_{name}"][i] = v, True
                if name == "success":
                    success[i] = bool(v)
        final_info["metrics"], final_info["_metrics"] = metrics, done.copy()
        if "success" in metrics:
            final_info["is_success"], final_info["_is_success"] = success, metrics["_success"].copy()
        infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
        infos["final_info"], infos["_final_info"] = final_info, done.copy()
        return infos
