"""Configs reach Python through the CLI's loader: bad input raises ValueError with the same
``file:line: key: message`` line that ``hwmrl config`` prints (compared with the CLI itself
where its binary is built, as ``scripts/test`` does)."""

import os
import subprocess
from pathlib import Path

import pytest

import hwmrl
from conftest import REPO

CASES = {
    "unknown nav key": ("env:\n  id: nav\n  nav:\n    resolutin: 16\n",
                        "exp.yaml:4: env.nav.resolutin: unknown key"),
    "out of range": ("env:\n  id: nav\n  nav:\n    resolution: 16\n    max_steps: 0\n",
                     "exp.yaml:5: env.nav.max_steps:"),
    "missing include": ("include: nothere.yaml\nenv: {id: nav}\n", "nothere.yaml"),
    "an obstacle count no scene holds": (
        "env:\n  id: nav\n  nav: {resolution: 16, obstacles: {preset: dense, count: 150}}\n",
        "exp.yaml:3: env.nav.obstacles.count:"),
    "not the navigation env": ("env:\n  id: CartPole-v1\n", "exp.yaml:2: env.id:"),
}


def cli_error(path: Path) -> str | None:
    """``hwmrl config``'s error line, when the CLI binary is built."""
    binary = Path(os.environ.get("HWMRL_BIN", REPO / "target" / "release" / "hwmrl"))
    if not binary.exists():
        return None
    out = subprocess.run([binary, "config", "--config", path], capture_output=True, text=True)
    assert out.returncode == 2, out
    return out.stderr.strip().splitlines()[-1]


@pytest.mark.parametrize("name", sorted(CASES))
def test_located_errors_are_the_clis(tmp_path, name):
    text, expect = CASES[name]
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as err:
        hwmrl.NavEnv(str(path))
    message = str(err.value)
    assert message.startswith(str(path.parent)) and expect in message, message
    assert "\n" not in message
    if name == "not the navigation env":
        return  # `hwmrl config` takes any env
    cli = cli_error(path)
    if cli is not None:
        assert message == cli.removeprefix("error: ")


def test_include_and_overrides_resolve_as_in_the_cli(tmp_path):
    (tmp_path / "base.yaml").write_text("env:\n  id: nav\n  nav: {resolution: 16}\n")
    (tmp_path / "exp.yaml").write_text("include: base.yaml\nenv: {num_envs: 2}\n")
    env = hwmrl.NavVectorEnv(str(tmp_path / "exp.yaml"), max_steps=30)
    assert env.num_envs == 2 and env.single_observation_space["rgb"].shape == (3, 16, 16)
    assert "max_steps: 30" in hwmrl.resolved_config(str(tmp_path / "exp.yaml"), max_steps=30)


def test_override_errors_name_the_set_argument():
    with pytest.raises(ValueError, match=r"^--set env\.nav\.resolutin=16: env\.nav\.resolutin: "):
        hwmrl.NavEnv(resolutin=16)
    with pytest.raises(ValueError, match=r"env\.nav\.obstacles\.preset"):
        hwmrl.NavEnv(obstacles__preset="crowded")


def test_dict_configs_and_presets():
    env = hwmrl.NavEnv({"env": {"id": "nav", "nav": {"resolution": 16}}})
    assert env.observation_space["depth"].shape == (1, 16, 16)
    with pytest.raises(ValueError, match=r"^<dict>:\d+: env\.nav\.resolution: "):
        hwmrl.NavEnv({"env": {"id": "nav", "nav": {"resolution": "big"}}})
    with pytest.raises(ValueError, match="preset: `crowded` is not one of static, mild, dense"):
        hwmrl.NavEnv(preset="crowded")
    with pytest.raises(ValueError, match="either config or preset"):
        hwmrl.NavEnv("x.yaml", preset="static")
