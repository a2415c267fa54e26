"""The detector tests' shared data: the simulator's 8 s runs (from the root conftest) and fitted detectors."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from detectors import REGISTRY
from gmmcd_env import ENV_ID


@pytest.fixture(scope="session")
def fit_data(excitation_8s):
    """Collision-free excitation data of the as-built arm, 8 s."""
    return excitation_8s


@pytest.fixture(scope="session")
def test_data(pushed_8s):
    """Test motion with pushes, 8 s (seed 1: two strong observable pushes, on the upper arm and the forearm)."""
    return pushed_8s


def pytest_collection_modifyitems(items):
    """The tests of ``fitted`` run on one xdist worker (``--dist loadgroup``), so that it is fitted once, not once
    per worker."""
    here = Path(__file__).parent
    for item in items:  # every item of the session comes here: only this directory's use this fixture
        if item.path.is_relative_to(here) and "fitted" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("fitted"))


@pytest.fixture(scope="session")
def fitted(fit_data):
    """Every registry detector with defaults, fitted once on the excitation data."""
    return {name: cls().fit(fit_data) for name, cls in REGISTRY.items()}


@pytest.fixture(scope="session")
def online_run():
    """(obs, info) of every step of the online rollout from reset(seed=5), 4 s, alarm off."""
    env = gym.make(ENV_ID, episode_seconds=4)
    env.reset(seed=5)
    steps = []
    for _ in range(env.unwrapped.episode_steps):
        obs, _, terminated, truncated, info = env.step(0)
        info = dict(info, qd=np.array(info["qd"], dtype=float), residual=np.array(info["residual"], dtype=float))
        steps.append((np.array(obs), info))
        if terminated or truncated:
            break
    env.close()
    return steps
