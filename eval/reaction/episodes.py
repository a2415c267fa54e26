"""One reaction episode of a policy and its figures: the unit that the evaluation and the learning curves run."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd


def run_episode(env: gym.Env, policy, seed: int, trace: bool = False) -> tuple[dict[str, Any], pd.DataFrame | None]:
    """One reaction episode: its figures (``COLUMNS`` less the labels) and optionally its force trace. A
    baseline's reactions are counted, and those it starts after the person has withdrawn: false alarms."""
    obs, info = env.reset(seed=seed)
    total, rows, done, late_reactions = 0.0, [], False, 0
    counts = hasattr(policy, "reactions")
    if trace:
        rows.append((0.0, info["contact_force"]))
    while not done:
        before = policy.reactions if counts else 0
        action, _ = policy.predict(obs, deterministic=True)
        if counts and policy.reactions > before and not info["contact_present"]:
            late_reactions += 1
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        done = terminated or truncated
        if trace:
            rows.append((info["time_since_trigger"], info["contact_force"]))
    figures = {**info["reaction"], "success": bool(info["is_success"]), "return": total,
               "reactions": policy.reactions if counts else np.nan,
               "reactions_after_withdrawal": late_reactions if counts else np.nan}
    return figures, (pd.DataFrame(rows, columns=["t", "contact_force_n"]) if trace else None)
