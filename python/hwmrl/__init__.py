"""hwmrl's indoor navigation world among moving obstacles as gymnasium environments.

``hwmrl.NavEnv`` is a ``gymnasium.Env``, ``hwmrl.NavVectorEnv`` a ``gymnasium.vector.VectorEnv``
over the Rust ``VecEnv``; both read the YAML configs and presets the ``hwmrl`` CLI reads. The
presets are registered as ``hwmrl/Nav-Static-v0``, ``hwmrl/Nav-Mild-v0`` and
``hwmrl/Nav-Dense-v0`` (``gymnasium.make`` and ``gymnasium.make_vec``).
"""

import gymnasium as gym

from ._hwmrl import env_seed, presets
from ._source import resolved_config
from .env import NavEnv
from .vector import NavVectorEnv

__all__ = ["NavEnv", "NavVectorEnv", "env_seed", "presets", "resolved_config", "env_id"]


def env_id(preset: str) -> str:
    """The gymnasium id of a preset (``static`` -> ``hwmrl/Nav-Static-v0``)."""
    return f"hwmrl/Nav-{preset.capitalize()}-v0"


for _preset in presets():
    if env_id(_preset) not in gym.registry:
        gym.register(
            id=env_id(_preset),
            entry_point="hwmrl.env:NavEnv",
            vector_entry_point="hwmrl.vector:NavVectorEnv",
            kwargs={"preset": _preset},
        )
