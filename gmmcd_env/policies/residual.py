"""The react task as a residual on a baseline: an agent corrects a safe controller instead of replacing it.

Residual policy learning (Silver, Allen, Tenenbaum and Kaelbling, "Residual policy learning",
arXiv:1812.06298, 2018; Johannink et al., "Residual reinforcement learning for robot control", ICRA
2019): the env's action is the base policy's plus a learnt correction, ``clip(base + scale * a)``, and
the agent sees the base's action beside the observation. A zero correction is the base policy exactly,
so training starts from the baseline rather than from an arm thrown about by exploration.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.policies.reaction import BASELINES, ReactionPolicy

# The correction's full scale, as a share of the action's (ours): a quarter of the arm's 180 deg/s, about the
# test motion's joint speeds, so a correction can redirect the base's motion, but exploring around zero does
# not throw the arm about.
RESIDUAL_SCALE = 0.25


def combined_action(base_action: np.ndarray, correction: np.ndarray, scale: float = RESIDUAL_SCALE) -> np.ndarray:
    """The env's action: the base's plus the scaled correction, inside the action box."""
    return np.clip(np.asarray(base_action) + scale * np.clip(correction, -1.0, 1.0), -1.0, 1.0).astype(np.float32)


def augmented_observation(observation: np.ndarray, base_action: np.ndarray) -> np.ndarray:
    """What the residual agent sees: the env's observation, then the base's action."""
    return np.concatenate([observation, base_action]).astype(np.float32)


def make_base(env: gym.Env, base: str) -> ReactionPolicy:
    """Baseline ``base`` bound to ``env``, with a clear error for an unknown name."""
    if base not in BASELINES:
        raise ValueError(f"residual base: expected one of {sorted(BASELINES)}, got {base!r}")
    return BASELINES[base](env)


class ResidualReaction(gym.Wrapper):
    """A react env whose action is a correction to baseline ``base``'s (``Box(-1, 1, (4,))``, ``scale`` of
    the env's action per unit) and whose observation ends with the base's action."""

    def __init__(self, env: gym.Env, base: str, scale: float = RESIDUAL_SCALE):
        super().__init__(env)
        if not (isinstance(scale, (int, float)) and 0 < scale <= 2):
            raise ValueError(f"scale: expected a share of the action in (0, 2], got {scale!r}")
        self.base_name, self.scale = base, float(scale)
        self.base = make_base(env, base)
        inner = env.observation_space
        self.observation_space = spaces.Box(np.concatenate([inner.low, -np.ones(N_JOINTS)]).astype(np.float32),
                                            np.concatenate([inner.high, np.ones(N_JOINTS)]).astype(np.float32))
        self.action_space = spaces.Box(-1.0, 1.0, (N_JOINTS,), dtype=np.float32)
        self._base_action = np.zeros(N_JOINTS, np.float32)

    def reset(self, **kwargs: Any):
        observation, info = self.env.reset(**kwargs)
        self._base_action = self.base.predict(observation)[0]
        return augmented_observation(observation, self._base_action), info

    def step(self, action):
        a = np.asarray(action, dtype=float)
        if a.shape != (N_JOINTS,) or not np.isfinite(a).all():
            raise ValueError(f"action: expected {N_JOINTS} finite corrections in [-1, 1], got {action!r}")
        observation, reward, terminated, truncated, info = self.env.step(combined_action(self._base_action, a,
                                                                                           self.scale))
        self._base_action = self.base.predict(observation)[0]
        return augmented_observation(observation, self._base_action), reward, terminated, truncated, info
