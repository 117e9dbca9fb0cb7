"""gymnasium spaces from the env's field descriptions (name, dtype, shape, low, high), so
whatever fields the Rust env declares appear here unchanged."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def dict_space(fields: list[tuple[str, str, list[int], float, float]]) -> spaces.Dict:
    return spaces.Dict({
        name: spaces.Box(low=low, high=high, shape=tuple(shape), dtype=np.dtype(dtype))
        for name, dtype, shape, low, high in fields
    })
