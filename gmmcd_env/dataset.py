"""Tidy datasets of rolled-out episodes: one row per control step, as detectors read them."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from gmmcd_env.arm import N_JOINTS
from gmmcd_env.registration import ENV_ID

PER_JOINT = {"q": "q", "qd": "qd", "tau_cmd": "tau_cmd", "r": "residual", "tau_ext": "tau_ext"}  # column: info key


def dataset_columns(n: int = N_JOINTS) -> list[str]:
    """Column order of a dataset of an n-joint arm."""
    joints = [f"{name}{i}" for name in PER_JOINT for i in range(1, n + 1)]
    return ["episode", "t", *joints, "f_ext", "in_collision", "push_id", "push_kind", "push_target"]


def rollout(env: gym.Env, seed: int, episode: int = 0) -> pd.DataFrame:
    """One episode of ``env`` from ``reset(seed=seed)`` with the alarm off, as a tidy DataFrame."""
    env.reset(seed=seed)
    base = env.unwrapped
    steps = base.episode_steps
    t = np.empty(steps)
    joint = {name: np.empty((steps, N_JOINTS)) for name in PER_JOINT}
    f_ext, in_collision, push_id = np.empty(steps), np.empty(steps, dtype=bool), np.empty(steps, dtype=np.int64)
    for k in range(steps):
        _, _, _, _, info = env.step(0)
        t[k], f_ext[k], in_collision[k], push_id[k] = info["t"], info["f_ext"], info["in_collision"], info["push_id"]
        for name, key in PER_JOINT.items():
            joint[name][k] = info[key]
    columns: dict[str, Any] = {"episode": np.full(steps, episode, dtype=np.int64), "t": t}
    for name in PER_JOINT:
        for i in range(N_JOINTS):
            columns[f"{name}{i + 1}"] = joint[name][:, i]
    columns.update(f_ext=f_ext, in_collision=in_collision, push_id=push_id)
    kinds = np.array([p.kind for p in base.pushes] + [""], dtype=object)
    targets = np.array([p.target for p in base.pushes] + [""], dtype=object)
    columns["push_kind"] = pd.Categorical(kinds[push_id], categories=["", "hard", "soft"])
    columns["push_target"] = pd.Categorical(targets[push_id], categories=["", "link1", "link2", "link3", "link4", "ee"])
    return pd.DataFrame(columns)


def iter_episodes(episodes: int = 1, seed: int = 0, **env_kwargs: Any) -> Iterator[pd.DataFrame]:
    """Roll out ``episodes`` episodes one by one; episode k starts from ``reset(seed=seed + k)``."""
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes: expected an int >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative int, got {seed!r}")
    env = gym.make(ENV_ID, **env_kwargs)
    try:
        for k in range(int(episodes)):
            yield rollout(env, int(seed) + k, k)
    finally:
        env.close()


def collect(episodes: int = 1, seed: int = 0, **env_kwargs: Any) -> pd.DataFrame:
    """Tidy DataFrame of rolled-out episodes (env kwargs as for ``gymnasium.make``).

    One row per control step with columns ``episode, t, q{i}, qd{i}, tau_cmd{i}, r{i}, tau_ext{i},
    f_ext, in_collision, push_id, push_kind, push_target`` (i = 1..4). Episode k is the rollout that
    ``reset(seed=seed + k)`` gives, so offline and online runs can be compared. ``df.attrs`` records
    the arguments.
    """
    frame = pd.concat(list(iter_episodes(episodes, seed, **env_kwargs)), ignore_index=True)
    frame.attrs.update({"gmmcd_env": ENV_ID, "seed": int(seed), "episodes": int(episodes),
                        "env_kwargs": {k: repr(v) for k, v in env_kwargs.items()}})
    return frame

