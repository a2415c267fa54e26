"""What a privileged policy reaches on the hand scenario: an oracle that reads the simulator's truth.

    python benchmarks/hand_success_bound.py [--arm-seeds 0] [--seeds 2000-2047] [--csv out.csv]

Is "twice ignore's success" reachable on the ``hand`` scenario under the unchanged success rule (late force
<= 5 N over the window's second half, and back within 0.05 rad of the moving reference at the window's end)?
The hand follows a yielding link with a lag of ``FOLLOW_TIME``, so the force only stays low while the link keeps
moving away, and every radian given must be returned between the release and the window's end. This runs
privileged policies through the env's impedance action that know the contact (normal, point, link, the
press's depth and timing, the hand's surface) and the moving reference:

- ``oracle-yield``: from the trigger, while the person presses, offset the moving reference so that the link's
  point recedes along the normal at the rate that holds the hand's quasi-static force at 4 N (the hand's
  following, the press's rise and the reference's own motion, plus a correction), through the least largest
  joint motion (every joint by about the same angle) and within the joints' limits and velocity headroom;
  come back towards the reference as far as the force allows; the instant the person has withdrawn, return to
  the moving reference as fast as the action allows (the arm's velocity limit, per joint).
- ``oracle-late-L``: the same, but tracking the reference until L seconds before the window's second half,
  whose force alone is judged.

The bound is the per-episode best of the oracles and ``ignore`` (an oracle can pick its strategy per episode): a
bound over these strategies, not over every policy.
It is compared with the baselines on the same seeds (the tuning seeds; never the evaluation seeds 1000-1029),
with paired bootstrap CIs over episodes, and every failure of the bound is classed as force (late force > 5 N),
recovery, or both, with the slack (release to the window's end).

On arm 0, seeds 2000-2047 (about 3 min): ignore 44 %, stop 25 %, admittance 38 %, oracle-yield 83 %, the bound
90 % (2.05 x ignore; bound - 2 x ignore +2 pp, 95 % CI [-25, +27]). The bound's failures: three presses of
17-20 N that push the point to the end of the arm's reach along the normal, one such force failure, and one
return (0.53 rad) that 0.33 s of slack does not fit.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
from scipy.stats import bootstrap

from eval.cli.common import seed_list
from eval.reaction.episodes import run_episode
from gmmcd_env import REACT_ENV_ID
from gmmcd_env.core.constants import CONTROL_DT, N_JOINTS
from gmmcd_env.envs.react import VELOCITY_SCALE, ReactionEnv
from gmmcd_env.policies.reaction import BASELINES, ReactionPolicy
from gmmcd_env.sim.arm import JOINT_LIMITS
from gmmcd_env.sim.dynamics import ArmDynamics
from gmmcd_env.tasks.contacts import FOLLOW_TIME, POSTURE_STIFFNESS

BASELINE_NAMES = ("ignore", "stop", "admittance")
TARGET_FORCE = 4.0  # N: the oracles' force while they yield, below the 5 N relief level
LEADS = (0.1, 0.2, 0.3)  # s before the window's second half at which oracle-late starts to yield
CORRECTION_TIME = 0.1  # s: the time constant in which the oracles correct their position along the normal
MAX_ACCELERATION = 3.0  # m/s^2: the most the oracles change their rate along the normal
SOFT_SIGN = 0.1  # the share of the largest lever below which a joint's share of the yield fades out
LIMIT_MARGIN = 0.05  # rad: the oracles yield with no joint closer than this to its limit


@dataclass(frozen=True)
class OracleConfig:
    """One privileged strategy: its target force and when it starts to yield (None: at the trigger, else this
    many seconds before the window's second half)."""

    name: str
    target_force: float = TARGET_FORCE
    lead: float | None = None


ORACLES = (OracleConfig("oracle-yield"), *(OracleConfig(f"oracle-late-{lead}", lead=lead) for lead in LEADS))


class Oracle(ReactionPolicy):
    """A privileged reaction: q_des = the moving reference + an offset, steered from the truth.

    The offset moves along the joint direction of least largest joint angle per metre of the contact point along
    the normal; its rate along the normal is steered towards what keeps the hand's quasi-static force at the
    target, and changes by at most ``MAX_ACCELERATION`` per second so that the link never runs away from the
    hand (whose posture can accelerate it at only a few m/s^2: a hand left behind comes back as an impact).
    """

    def __init__(self, env: gym.Env, config: OracleConfig):
        super().__init__(env)
        self.config = config
        self.name = config.name
        self._kinematics = ArmDynamics()  # the env's nominal kinematics, in a workspace of its own
        self._offset, self._rate = np.zeros(N_JOINTS), 0.0

    def predict(self, observation: np.ndarray, state=None, episode_start=None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        env: ReactionEnv = self.env
        if float(observation[-1]) <= 0.0:  # a new episode
            self._offset, self._rate = np.zeros(N_JOINTS), 0.0
        k, reference, contact = env.step_index, env.reference, env.contact
        t = k * CONTROL_DT
        second_half = env.trigger_time + 0.5 * env.reaction_seconds
        start = env.trigger_time if self.config.lead is None else second_half - self.config.lead
        direction = np.zeros(N_JOINTS)
        if not contact.present:  # withdrawn: back to the reference at the action's limit
            self._offset, self._rate = np.zeros(N_JOINTS), 0.0
        else:
            p, jn = self._point(env.hardware.q)
            direction = self._direction(jn, reference.q[k] + self._offset)
            given = float(jn @ self._offset)  # the offset's length along the normal
            wanted = self._yield_rate(env, p, float(jn @ reference.qd[k])) if t >= start else 0.0
            headroom = np.maximum(VELOCITY_SCALE - np.abs(reference.qd[k]), 0.0)
            self._steer(wanted, given, env.steps_per_action * CONTROL_DT,
                        float(np.min(headroom / np.maximum(np.abs(direction), 1e-9))))
            self._offset = self._offset + self._rate * env.steps_per_action * CONTROL_DT * direction
        return self._action(reference.q[k] + self._offset, reference.qd[k] + self._rate * direction), None

    def _point(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """The contact point's position along the normal and J^T n at ``q``."""
        spec = self.env.contact.spec
        position, jac, _ = self._kinematics.point_frame(q, spec.link, spec.point)
        return float(spec.normal @ position), jac.T @ spec.normal

    def _gap_for(self, force: float) -> float:
        """How far behind the posture's equilibrium (along the normal) the link's point stands under a quasi-static
        ``force``: the posture's spring in series with the tissue."""
        return force * (1.0 / POSTURE_STIFFNESS + 1.0 / self.env.contact.spec.region.stiffness)

    def _yield_rate(self, env: ReactionEnv, point: float, reference_rate: float) -> float:
        """The offset's rate along the normal that keeps the point at the target force's gap from the equilibrium:
        the hand's following and the press's rise, less the reference's own motion, plus a correction."""
        contact = env.contact
        equilibrium, press_rate = contact.equilibrium(env.step_index * CONTROL_DT)
        follow_rate = (point - contact.surface) / FOLLOW_TIME
        excess = equilibrium - point - self._gap_for(self.config.target_force)
        return follow_rate + press_rate + excess / CORRECTION_TIME - reference_rate

    @staticmethod
    def _direction(jn: np.ndarray, q_des: np.ndarray) -> np.ndarray:
        """The joint motion per metre of the point along the normal: every joint by about the same angle (the
        least largest joint angle), with a soft sign so that it turns smoothly where a joint's lever crosses zero,
        and none from a joint that its limit (within ``LIMIT_MARGIN``) blocks that way."""
        weights = np.tanh(jn / (SOFT_SIGN * float(np.abs(jn).max())))
        low, high = JOINT_LIMITS[:, 0] + LIMIT_MARGIN, JOINT_LIMITS[:, 1] - LIMIT_MARGIN
        weights[((weights > 0) & (q_des >= high)) | ((weights < 0) & (q_des <= low))] = 0.0
        lever = float(jn @ weights)
        return weights / lever if lever > 1e-6 else np.zeros_like(jn)

    def _steer(self, wanted: float, given: float, held: float, fastest: float) -> None:
        """Move the rate towards ``wanted`` within the acceleration limit and the joints' velocity headroom
        (``fastest``, m/s along the normal), and never past the reference into the hand."""
        self._rate += float(np.clip(wanted - self._rate, -MAX_ACCELERATION * held, MAX_ACCELERATION * held))
        self._rate = float(np.clip(self._rate, -fastest, fastest))
        if given + self._rate * held < 0.0:
            self._rate = -given / held


def run_policy(env: gym.Env, policy, seeds: tuple[int, ...]) -> list[dict]:
    """The policy's episodes on ``seeds``, their figures and the contact's timing."""
    rows = []
    for seed in seeds:
        figures, _ = run_episode(env, policy, seed)
        spec = env.unwrapped.contact.spec
        window = env.unwrapped.reaction_seconds
        delay = figures["trigger_delay_s"]
        rows.append({**figures, "seed": seed, "press_force_n": spec.press_depth * POSTURE_STIFFNESS,
                     "press_s": spec.duration, "slack_s": window + delay - spec.duration,
                     "judged_press_s": max(spec.duration - delay - 0.5 * window, 0.0)})
    return rows


def paired(difference: np.ndarray) -> str:
    """Mean (percentage points) and its 95 % paired bootstrap CI."""
    if np.all(difference == difference[0]):
        return f"{100 * difference[0]:+.1f} [exact]"
    ci = bootstrap((difference,), np.mean, n_resamples=5000, random_state=0, method="percentile").confidence_interval
    return f"{100 * difference.mean():+.1f} [{100 * ci.low:+.1f}, {100 * ci.high:+.1f}]"


def failure_class(row: pd.Series, relief: float, tolerance: float) -> str:
    forced, unrecovered = row["late_peak_force_n"] > relief, row["recovery_error_rad"] > tolerance
    return "both" if forced and unrecovered else "force" if forced else "recovery" if unrecovered else "none"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm-seeds", type=seed_list, default=(0,), metavar="A-B")
    parser.add_argument("--seeds", type=seed_list, default=tuple(range(2000, 2048)), metavar="A-B",
                        help="episode seeds (the tuning seeds; keep off the evaluation seeds 1000-1029)")
    parser.add_argument("--csv", type=Path, help="write every episode's figures here")
    args = parser.parse_args()
    rows = []
    for arm_seed in args.arm_seeds:
        env = gym.make(REACT_ENV_ID, reaction="hand", arm_seed=arm_seed)
        policies = [*(BASELINES[name](env) for name in BASELINE_NAMES), *(Oracle(env, c) for c in ORACLES)]
        for policy in policies:
            rows += [{"policy": policy.name, "arm_seed": arm_seed, **row} for row in run_policy(env, policy, args.seeds)]
            print(f"arm {arm_seed} {policy.name}: {np.mean([r['success'] for r in rows[-len(args.seeds):]]):.0%}",
                  flush=True)
        relief, tolerance = env.unwrapped.relief_force, env.unwrapped.recovery_tolerance
        env.close()
    episodes = pd.DataFrame(rows)
    if args.csv:
        episodes.to_csv(args.csv, index=False)
    success = episodes.pivot_table(index=["arm_seed", "seed"], columns="policy", values="success").astype(float)
    family = [c.name for c in ORACLES] + ["ignore"]
    success["bound"] = success[family].max(axis=1)
    ignore = success["ignore"].to_numpy()
    print(f"\nHand scenario, arms {list(args.arm_seeds)}, {len(args.seeds)} seeds each ({len(success)} episodes); "
          f"bound = per-episode best of {family}\n")
    table = [{"policy": name, "success %": round(100 * success[name].mean(), 1),
              "- ignore (pp, 95 % CI)": paired(success[name].to_numpy() - ignore),
              "- 2 x ignore (pp, 95 % CI)": paired(success[name].to_numpy() - 2 * ignore)}
             for name in [*BASELINE_NAMES, *(c.name for c in ORACLES), "bound"]]
    print(pd.DataFrame(table).to_markdown(index=False))
    by_episode = episodes.set_index(["arm_seed", "seed"])
    best = success[family].idxmax(axis=1)  # the bound's strategy per episode (the first of the best)
    chosen = pd.DataFrame([by_episode[by_episode["policy"] == name].loc[key] for key, name in best.items()])
    chosen["strategy"] = best.to_numpy()
    chosen["failure"] = chosen.apply(failure_class, axis=1, relief=relief, tolerance=tolerance)
    print("\nThe bound's episodes: failure class (late force > 5 N, recovery error > 0.05 rad), slack = release to "
          "window end\n")
    columns = ["strategy", "success", "failure", "press_force_n", "trigger_delay_s", "press_s", "judged_press_s",
               "slack_s", "late_peak_force_n", "recovery_error_rad"]
    print(chosen[columns].round(3).to_markdown())
    print("\n" + chosen["failure"].value_counts().to_string())


if __name__ == "__main__":
    main()
