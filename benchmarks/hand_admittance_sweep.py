"""Why no baseline doubles ``ignore``'s success on the hand: admittance's failures, and its settings around them.

    python benchmarks/hand_admittance_sweep.py [--arm-seed 0] [--seeds 2000-2047]

On the tuning seeds (never the evaluation seeds 1000-1029) this prints, for ``ignore``, ``admittance`` at its
registered settings and at a lower dead band, a lower damping and a faster, earlier return (and ``stop`` and
``float`` with the faster return): the success and every failure's class (the late force above 5 N over the window's
second half, the recovery error above 0.05 rad, or both). Then, for the registered admittance, what the arm's own
signals show while the judged half's force is above 5 N: the true external joint torque and the estimate the
baseline yields on (the residual low-passed at 50 ms), both as the largest over joints, and the baseline's phase.
If the estimate is above the dead band there, the arm is yielding and the hand is following it.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import pandas as pd
from hand_success_bound import failure_class, run_policy  # this script's directory is on the path

from eval.cli.common import seed_list
from gmmcd_env import REACT_ENV_ID
from gmmcd_env.policies.reaction import BASELINES, CONTACT_OVER_LEVEL

VARIANTS: tuple[tuple[str, dict[str, float]], ...] = (
    ("ignore", {}), ("admittance", {}), ("admittance", {"dead_band": 0.5}), ("admittance", {"dead_band": 0.3}),
    ("admittance", {"damping": 0.5}), ("admittance", {"dead_band": 0.5, "damping": 0.5}),
    ("admittance", {"dead_band": 0.3, "damping": 0.3}), ("admittance", {"return_speed": 3.0}),
    ("admittance", {"return_speed": 3.0, "over_seconds": 0.1}), ("stop", {"return_speed": 3.0}),
    ("float", {"return_speed": 3.0}))


def sweep(env: gym.Env, seeds: tuple[int, ...]) -> pd.DataFrame:
    """Each variant's success and failure classes on ``seeds``."""
    unwrapped, rows = env.unwrapped, []
    for name, settings in VARIANTS:
        episodes = pd.DataFrame(run_policy(env, BASELINES[name](env, **settings), seeds))
        classes = episodes.apply(failure_class, axis=1, relief=unwrapped.relief_force,
                                 tolerance=unwrapped.recovery_tolerance).value_counts()
        rows.append({"policy": name, "settings": ", ".join(f"{k} {v:g}" for k, v in settings.items()) or "registered",
                     "success %": round(100 * episodes["success"].mean(), 1),
                     **{f"fails: {c}": int(classes.get(c, 0)) for c in ("force", "recovery", "both")},
                     "peak force N": round(episodes["peak_force_n"].mean(), 1)})
    return pd.DataFrame(rows)


def while_pressed(env: gym.Env, seeds: tuple[int, ...]) -> pd.DataFrame:
    """The registered admittance's episodes with the judged half's force above the relief level: what its signals
    showed at those agent steps (means over them)."""
    unwrapped, policy, rows = env.unwrapped, BASELINES["admittance"](env), []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        done, pressed = False, []
        while not done:
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if (info["time_since_trigger"] >= 0.5 * unwrapped.reaction_seconds
                    and info["contact_force"] > unwrapped.relief_force):
                pressed.append((info["contact_force"], np.abs(info["tau_ext"]).max(), np.abs(policy.estimate).max(),
                                policy.phase == "react"))
        if pressed:
            force, torque, estimate, reacting = np.array(pressed).T
            rows.append({"seed": seed, "steps": len(pressed), "force N": force.mean(), "true torque Nm": torque.mean(),
                         "estimate Nm": estimate.mean(), "estimate above band": (estimate >= CONTACT_OVER_LEVEL).mean(),
                         "reacting": reacting.mean(), "success": bool(info["is_success"])})
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm-seed", type=int, default=0)
    parser.add_argument("--seeds", type=seed_list, default=tuple(range(2000, 2048)), metavar="A-B",
                        help="episode seeds (the tuning seeds; keep off the evaluation seeds 1000-1029)")
    args = parser.parse_args()
    env = gym.make(REACT_ENV_ID, reaction="hand", arm_seed=args.arm_seed)
    print(f"hand, arm {args.arm_seed}, seeds {args.seeds[0]}-{args.seeds[-1]}:\n")
    print(sweep(env, args.seeds).to_markdown(index=False))
    pressed = while_pressed(env, args.seeds)
    print(f"\nadmittance: {len(pressed)} episodes with the judged half's force above {env.unwrapped.relief_force:g} N; "
          "at those steps (means):\n")
    print(pressed.round(2).to_markdown(index=False))
    print("\nover those episodes:\n" + pressed.drop(columns=["seed", "success"]).mean().round(2).to_string())
    env.close()


if __name__ == "__main__":
    main()
