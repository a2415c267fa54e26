"""The external-torque estimate out of contact: what the baselines' contact-over level must stay above.

    python benchmarks/reaction_noise.py [--seconds 20] [--arms 0 1 2]

The reaction baselines read the residual low-passed at ESTIMATE_TIME_CONSTANT and call a contact over once every
joint's estimate has stayed below CONTACT_OVER_LEVEL for CONTACT_OVER_SECONDS. Out of contact the estimate is the
residual's collision-free part (model error, friction, quantisation). This prints, per joint, its 99th and 99.9th
percentile and maximum over collision-free tracking runs of the test motion (LowCostArm-v1, no pushes) and over the
held arm after a hand has let go (`stop`, from 0.4 s after the person withdrew), updated at the agent's 100 Hz
exactly as the baselines do.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from gmmcd_env import ENV_ID, REACT_ENV_ID
from gmmcd_env.core.constants import CONTROL_DT
from gmmcd_env.policies.reaction import CONTACT_OVER_LEVEL, ESTIMATE_TIME_CONSTANT, Stop

AGENT_STEPS = 5  # control steps per agent step at 100 Hz


def tracking_estimates(arm_seed: int, seconds: float) -> np.ndarray:
    """|estimate| per agent step of a collision-free tracking run (after a 1 s settling)."""
    env = gym.make(ENV_ID, pushes=False, episode_seconds=seconds, arm_seed=arm_seed)
    env.reset(seed=0)
    decay = np.exp(-AGENT_STEPS * CONTROL_DT / ESTIMATE_TIME_CONSTANT)
    estimate, rows, k, done = None, [], 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(0)
        done = terminated or truncated
        k += 1
        if k % AGENT_STEPS:
            continue
        r = info["residual"]
        estimate = r.copy() if estimate is None else decay * estimate + (1 - decay) * r
        if k * CONTROL_DT > 1.0:
            rows.append(np.abs(estimate))
    env.close()
    return np.array(rows)


def held_estimates(arm_seed: int, seeds: range) -> np.ndarray:
    """|estimate| of ``stop`` holding the arm, from 0.4 s after the hand let go to the window's end."""
    env = gym.make(REACT_ENV_ID, reaction="hand", trigger="truth", arm_seed=arm_seed)
    policy = Stop(env, level=np.inf)  # never ends its reaction: it holds all window long
    rows = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        gone, done = None, False
        while not done:
            action, _ = policy.predict(obs)
            obs, _, _, done, info = env.step(action)
            if not info["contact_present"] and gone is None:
                gone = info["time_since_trigger"]
            if gone is not None and info["time_since_trigger"] > gone + 0.4:
                rows.append(np.abs(policy.estimate))
    env.close()
    return np.array(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0, help="tracking run per arm")
    parser.add_argument("--arms", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args()
    for label, runs in (("tracking", [tracking_estimates(a, args.seconds) for a in args.arms]),
                        ("held", [held_estimates(a, range(2100, 2140)) for a in args.arms])):
        x = np.concatenate(runs)
        print(f"{label:8s} {len(x) * AGENT_STEPS * CONTROL_DT:6.0f} s  p99 {np.round(np.quantile(x, 0.99, axis=0), 2)}  "
              f"p99.9 {np.round(np.quantile(x, 0.999, axis=0), 2)}  max {np.round(x.max(axis=0), 2)} Nm")
    print(f"CONTACT_OVER_LEVEL = {CONTACT_OVER_LEVEL} Nm")


if __name__ == "__main__":
    main()
