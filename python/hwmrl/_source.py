"""Turn the Python ways of naming a config into what the Rust loader takes.

A config is a YAML path, a dict (dumped as JSON, which is YAML, one key per line so that errors
name a line) or a preset name; keyword overrides become ``--set`` arguments under ``env.nav``
(``obstacles__preset="dense"`` is ``--set env.nav.obstacles.preset="dense"``), values dumped as
JSON, so the loader parses them as the CLI parses ``--set`` values.
"""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Mapping

from . import _hwmrl

#: Keys of the ``env`` section itself, not of ``env.nav``.
ENV_KEYS = ("num_envs", "threads")


def source(config: Any, preset: str | None) -> tuple[str, str]:
    """``(kind, value)`` for the Rust loader: ``path``, ``yaml`` or ``preset``."""
    if config is not None and preset is not None:
        raise ValueError("give either config or preset, not both")
    if isinstance(config, Mapping):
        return "yaml", json.dumps(config, indent=1)
    if isinstance(config, (str, os.PathLike)):
        return "path", os.fspath(config)
    if config is not None:
        raise TypeError(f"config must be a path, a dict or None, got {type(config).__name__}")
    return "preset", preset or "static"


def set_args(overrides: Mapping[str, Any], sets: Iterable[str] = ()) -> list[str]:
    """``--set KEY=VALUE`` arguments: keyword overrides first, then ``sets`` as given."""
    args = []
    for key, value in overrides.items():
        path = key.replace("__", ".")
        full = f"env.{path}" if path in ENV_KEYS else f"env.nav.{path}"
        args.append(f"{full}={json.dumps(value)}")
    return args + list(sets)


def resolved_config(config: Any = None, *, preset: str | None = None, sets: Iterable[str] = (),
                    **overrides: Any) -> str:
    """The resolved experiment as YAML, as ``hwmrl config`` prints it."""
    kind, value = source(config, preset)
    return _hwmrl.resolved_config(kind, value, set_args(overrides, sets))
