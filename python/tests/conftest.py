"""Shared settings: small, fast envs (16x16 views, short episodes so that truncation happens)."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: Overrides of ``env.nav`` for quick tests: tiny images, episodes cut at 40 steps.
SMALL = {"resolution": 16, "max_steps": 40}


@pytest.fixture
def repo() -> Path:
    return REPO


def actions_with_ends(rng, n: int):
    """Mostly forward and turns, with STOPs (which end an episode) now and then."""
    return rng.choice(4, size=n, p=[0.05, 0.55, 0.2, 0.2])
