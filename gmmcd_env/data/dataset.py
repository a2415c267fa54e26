"""Tidy datasets of rolled-out episodes: one row per control step, as detectors read them."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.core.signals import PER_JOINT, PUSH_KINDS, TARGETS
from gmmcd_env.core.validation import check_int
from gmmcd_env.envs.monitor import LowCostArmEnv, stack_infos
from gmmcd_env.envs.registration import ENV_ID


def record(env: gym.Env, seed: int, options: dict[str, Any] | None = None) -> dict[str, np.ndarray]:
    """Every step's info of one episode from ``reset(seed=seed, options=options)`` with the alarm off,
    stacked into arrays (steps x ...) under the info's keys."""
    steps = env.unwrapped.episode_steps
    if steps is None:
        raise ValueError("record: the env's episodes are never truncated (episode_seconds=None); "
                         "record a bounded episode, or step the env yourself")
    env.reset(seed=seed, options=options)
    if type(env) is LowCostArmEnv:  # the monitor env itself, unwrapped: its own loop, the same values
        return env.record_steps(steps)
    return stack_infos((env.step(0)[4] for _ in range(steps)), steps)


def rollout(env: gym.Env, seed: int, episode: int = 0) -> pd.DataFrame:
    """One episode of ``env`` from ``reset(seed=seed)`` with the alarm off, as a tidy DataFrame."""
    run = record(env, seed)
    steps = len(run["t"])
    columns: dict[str, Any] = {"episode": np.full(steps, episode, dtype=np.int64), "t": run["t"]}
    for name, key in PER_JOINT.items():
        for i in range(N_JOINTS):
            columns[f"{name}{i + 1}"] = run[key][:, i]
    push_id = run["push_id"].astype(np.int64)
    columns.update(f_ext=run["f_ext"], in_collision=run["in_collision"].astype(bool), push_id=push_id)
    pushes = env.unwrapped.pushes
    kinds = np.array([p.kind for p in pushes] + [""], dtype=object)  # index -1 is "no push"
    targets = np.array([p.target for p in pushes] + [""], dtype=object)
    columns["push_kind"] = pd.Categorical(kinds[push_id], categories=["", *PUSH_KINDS])
    columns["push_target"] = pd.Categorical(targets[push_id], categories=["", *TARGETS])
    return pd.DataFrame(columns)


def collect(episodes: int = 1, seed: int = 0, env_id: str = ENV_ID, **env_kwargs: Any) -> pd.DataFrame:
    """Tidy DataFrame of rolled-out episodes of ``env_id`` (env kwargs as for ``gymnasium.make``).

    One row per control step with columns ``episode, t, q{i}, qd{i}, tau_cmd{i}, r{i}, tau_ext{i},
    f_ext, in_collision, push_id, push_kind, push_target`` (i = 1..4). Episode k is the rollout that
    ``reset(seed=seed + k)`` gives, so offline and online runs can be compared. ``df.attrs`` records
    the arguments.
    """
    episodes, seed = check_int("episodes", episodes, minimum=1), check_int("seed", seed)
    env = gym.make(env_id, **env_kwargs)
    try:
        # collect owns the env and steps it in order, so gym.make's checking wrappers (a fifth of a
        # step's time, benchmarks/profile.md) have nothing to catch: step the env itself
        return frame_of(env.unwrapped, episodes, seed, env_kwargs)
    finally:
        env.close()


def frame_of(env: gym.Env, episodes: int, seed: int, env_kwargs: dict[str, Any]) -> pd.DataFrame:
    """The episodes of an existing env (possibly wrapped, e.g. by a recorder) as one frame."""
    frame = pd.concat([rollout(env, seed + k, k) for k in range(episodes)], ignore_index=True)
    frame.attrs.update({"gmmcd_env": env.spec.id if env.spec is not None else ENV_ID, "seed": seed,
                        "episodes": episodes, "env_kwargs": {k: repr(v) for k, v in env_kwargs.items()}})
    return frame

