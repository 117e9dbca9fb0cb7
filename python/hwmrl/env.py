"""``NavEnv``: one navigation env as a ``gymnasium.Env``."""

from __future__ import annotations

from typing import Any, Iterable

import gymnasium as gym
import numpy as np

from . import _hwmrl
from ._source import set_args, source
from .spaces import dict_space

DEPTH_DTYPES = ("uint16", "float32")


def float_depth(depth_dtype: str) -> bool:
    if depth_dtype not in DEPTH_DTYPES:
        raise ValueError(f"depth_dtype must be one of {DEPTH_DTYPES}, got {depth_dtype!r}")
    return depth_dtype == "float32"


def step_info(labels: dict[str, np.ndarray], metrics) -> dict[str, Any]:
    """A step's info: its labels and, when the episode ended, ``metrics`` and ``is_success``
    (the key Stable-Baselines3 logs as ``rollout/success_rate``)."""
    info: dict[str, Any] = dict(labels)
    if metrics is not None:
        info["metrics"] = dict(metrics)
        if "success" in info["metrics"]:
            info["is_success"] = bool(info["metrics"]["success"])
    return info


class NavEnv(gym.Env):
    """The navigation world (``hwmrl-envs``' ``NavEnv``) as a gymnasium env.

    ``config``: a YAML path or a dict of the experiment schema (only ``env`` is used), or
    ``None`` for ``preset`` (``static``, ``mild`` or ``dense``; default ``static``).
    ``overrides``: keys of ``env.nav`` (``resolution=32``, ``obstacles__preset="dense"``);
    ``sets``: ``--set`` arguments with full key paths. Bad keys or values raise ``ValueError``
    with the CLI's ``file:line: key: message``.

    Observations: a ``Dict`` of the env's fields (``rgb`` ``[3,H,W]`` u8, ``depth`` ``[1,H,W]`` u16
    or float32 metres with ``depth_dtype="float32"``, ``pose``, ``goal``, ``prev_action``,
    ``alert``, ``obstacles``, as toggled in ``env.nav.observations``). Actions: ``Discrete(4)``
    (stop, forward, left, right). ``info``: the step's labels (``semantic``, ``contact_moving``,
    ``d_obs``, ``reach``, ...) and, at an episode's end, ``metrics`` (``success``, ``spl``,
    ``collision``, ...) and ``is_success``. ``render()`` returns the top-down map.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, config: Any = None, *, preset: str | None = None, sets: Iterable[str] = (),
                 depth_dtype: str = "uint16", render_mode: str | None = None, **overrides: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        kind, value = source(config, preset)
        self._core = _hwmrl.NavCore(kind, value, set_args(overrides, sets), float_depth(depth_dtype))
        self.observation_space = dict_space(self._core.observation_fields())
        self.action_space = gym.spaces.Discrete(self._core.num_actions())
        #: The per-step labels in ``info``, described as the observation fields are.
        self.info_fields = self._core.info_fields()
        self.render_mode = render_mode
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"NavEnv.reset takes no options, got {sorted(options)}")
        if seed is None and not self._seeded:
            # Unseeded, as gymnasium: a seed drawn from fresh entropy.
            seed = int(self.np_random.integers(2**63))
        self._seeded = True
        return self._core.reset(seed), {}

    def step(self, action):
        obs, reward, terminated, truncated, labels, metrics = self._core.step(int(action))
        return obs, float(reward), terminated, truncated, step_info(labels, metrics)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render()
        return None
