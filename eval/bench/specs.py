"""The standard benchmark: a fixed set of as-built arms, each with collision-free excitation runs to fit
detectors on and separate pushed test runs to score them on, every seed pinned.

``bench-v1`` (the default, on LowCostArm-v1) is sized to rank. The arm is the unit of the
statistics, so its size is the number of arms. On bench-v0's protocol run on LowCostArm-v1 (6 arms,
3 x 40 s of fitting and 3 x 60 s of test runs each), the per-arm paired difference GMM - TR in FP at
90 % TP had a standard deviation of s = 4.1 points. The 95 % CI of a mean paired difference over n
arms is about t(0.975, n - 1) s / sqrt(n) wide on each side; at most 3 points needs n >= 10
(2.26 x 4.1 / sqrt(10) = 2.9). Six arms estimate s only loosely, so bench-v1 takes 16: an expected
half-width of 2.13 x 4.1 / 4 = 2.2 points, which stays within 3 points for s up to 5.6. The run's
``pairwise.csv`` reports the half-width it reached. The runs per arm stay those of bench-v0, so that
the arm, not the episode, carries the spread. ``bench-v1-quick`` (3 arms, one short run each) shows
the pipeline in well under a minute; its table says it is too small to rank.

The rollouts are simulated and cached by ``eval.bench.rollouts``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from gmmcd_env.envs.registration import ENV_ID, ENV_ID_V0
from gmmcd_env.tasks.pushes import PAPER_PROTOCOL

# The first seed of arm a's labelled runs is LABELLED_SEED + 100 a: far above every test seed (10000 + 100 a + k for
# the arms of every benchmark and the tuning arms), so that the supervised track never learns from a test run.
LABELLED_SEED = 1_000_000


@dataclass(frozen=True)
class Run:
    """One cached rollout: ``episodes`` episodes from ``reset(seed=seed + k)`` of ``env_id`` made with ``env``."""

    episodes: int
    seed: int
    env: tuple[tuple[str, Any], ...]
    env_id: str = ENV_ID

    def kwargs(self) -> dict[str, Any]:
        return dict(self.env)


@dataclass(frozen=True)
class ArmRuns:
    """The fitting and test rollouts of one as-built arm, and the labelled runs the supervised track learns from."""

    arm_seed: int
    fit: tuple[Run, ...]
    test: tuple[Run, ...]
    labelled: tuple[Run, ...] = ()


@dataclass(frozen=True)
class BenchmarkSpec:
    """A versioned benchmark: which arms, how much collision-free fitting data, how much test data."""

    name: str
    arm_seeds: tuple[int, ...]
    fit_excitation_seeds: tuple[int, ...] = (0, 1, 2)
    fit_seconds: float = 40.0  # per excitation trajectory (two 20 s periods)
    test_episodes: int = 3
    test_seconds: float = 60.0
    env: dict[str, Any] = field(default_factory=dict)  # extra env kwargs shared by every run
    env_id: str = ENV_ID
    headline: str = "all"  # the headline's positive class: "all" collision time, or "observable" (eval.scoring)
    protocol: str = ""  # how the env differs from its default, for readers (the description shows env otherwise)
    tier_arms: tuple[tuple[str, int], ...] = ()  # arms 0..n-1 on the tiers named here (sized per tier)
    # Pushed runs of the test motion per arm whose labels the supervised track learns from (0: that track is not run)
    labelled_episodes: int = 0

    def with_tier(self, tier: str) -> BenchmarkSpec:
        """The same benchmark on hardware tier ``tier`` (``gmmcd_env.sim.tiers``), named after it, on the arms
        sized for that tier (``tier_arms``; else the same arms)."""
        base = self.name.split(" (tier ")[0]
        arms = dict(self.tier_arms).get(tier)
        return replace(self, name=f"{base} (tier {tier})", env={**self.env, "tier": tier},
                       arm_seeds=self.arm_seeds if arms is None else tuple(range(arms)))

    def with_arms(self, count: int) -> BenchmarkSpec:
        """The same benchmark on its first ``count`` arms only (and on every tier)."""
        if not 1 <= count <= len(self.arm_seeds):
            raise ValueError(f"arms: expected 1 to {len(self.arm_seeds)} (the benchmark's arms), got {count!r}")
        return replace(self, arm_seeds=self.arm_seeds[:count],
                       tier_arms=tuple((tier, min(n, count)) for tier, n in self.tier_arms))

    def arms(self) -> list[ArmRuns]:
        """Every rollout of the benchmark, seeds pinned: the test seed of arm a is 10000 + 100 a, its labelled runs'
        LABELLED_SEED + 100 a (no test run of any arm starts there)."""
        out = []
        for arm in self.arm_seeds:
            base = {"arm_seed": arm, **self.env}
            fit = tuple(Run(1, 0, tuple(sorted({**base, "trajectory": "excitation", "pushes": False,
                                                   "excitation_seed": s, "episode_seconds": self.fit_seconds}.items())),
                            self.env_id)
                        for s in self.fit_excitation_seeds)
            test = (Run(self.test_episodes, 10_000 + 100 * arm,
                        tuple(sorted({"pushes": True, **base, "trajectory": "test",  # env may set a push protocol
                                      "episode_seconds": self.test_seconds}.items())), self.env_id),)
            labelled = tuple(replace(run, episodes=self.labelled_episodes, seed=LABELLED_SEED + 100 * arm)
                             for run in test if self.labelled_episodes)
            out.append(ArmRuns(arm, fit, test, labelled))
        return out

    def describe(self) -> str:
        setting = self.protocol or (f"env {self.env}" if self.env else "")
        tier = f"; tier {self.env['tier']}" if self.protocol and "tier" in self.env else ""
        headline = "; the headline counts observable collision time only" if self.headline == "observable" else ""
        return (f"{self.name} on {self.env_id}: arms {list(self.arm_seeds)}; fit on excitation trajectories "
                f"{list(self.fit_excitation_seeds)} "
                f"x {self.fit_seconds:.0f} s without pushes; test on {self.test_episodes} x {self.test_seconds:.0f} s "
                f"of the test motion with random pushes" + (f"; {setting}" if setting else "") + tier + headline)


# The supervised track's labelled runs (bench-v2 only): as many pushed episodes per arm as it tests on, chosen on
# tuning arms 900 and 901, where GB-sup had 0.77-0.98 % FP at 90 % TP from one labelled minute and 0.23-0.26 % from
# three (benchmarks/supervised_features.py).
# bench-v2: bench-v1's runs per arm, the paper's push protocol (gmmcd_env.tasks.pushes.PAPER_PROTOCOL) and a
# headline on observable collision time; one tier at a time, each sized as bench-v1 was, for a 95 % CI of at
# most +-3 points on the paired GMM - TR difference: n >= (t s / 3)^2 arms for the per-arm standard deviation
# s of that difference, which a first run of 16 arms per tier measured at 7.6 (paper), 19.5 (fine), 9.1 (worn)
# and 6.6 points (hobby). That gives 28, 186, 37 and 21 arms; with some margin 32, 40 and 24, and for fine 48,
# which leaves its half-width at about 6 points (186 arms would cost 12 times bench-v1): enough to resolve its
# difference of about -23 points, not to meet +-3. The pushes' targets and the 10 % along a joint axis follow
# the paper's text (see PAPER_PROTOCOL).
TIER_ARMS = (("paper", 32), ("fine", 48), ("worn", 40), ("hobby", 24))
V2 = {"env": {"pushes": PAPER_PROTOCOL, "tier": "paper"}, "headline": "observable",
      "protocol": "pushes as the paper gives them (PAPER_PROTOCOL)"}
BENCHMARKS = {
    "bench-v2": BenchmarkSpec("bench-v2", arm_seeds=tuple(range(32)), env_id=ENV_ID, tier_arms=TIER_ARMS,
                              labelled_episodes=3, **V2),
    "bench-v2-quick": BenchmarkSpec("bench-v2-quick", arm_seeds=(0, 1, 2), fit_excitation_seeds=(0,), fit_seconds=30.0,
                                    test_episodes=1, test_seconds=60.0, env_id=ENV_ID, labelled_episodes=1, **V2),
    "bench-v1": BenchmarkSpec("bench-v1", arm_seeds=tuple(range(16)), env_id=ENV_ID),
    "bench-v1-quick": BenchmarkSpec("bench-v1-quick", arm_seeds=(0, 1, 2), fit_excitation_seeds=(0,), fit_seconds=30.0,
                                    test_episodes=1, test_seconds=60.0, env_id=ENV_ID),
    "bench-v0": BenchmarkSpec("bench-v0", arm_seeds=(0, 1, 2, 3, 4, 5), env_id=ENV_ID_V0),
    "bench-v0-quick": BenchmarkSpec("bench-v0-quick", arm_seeds=(0, 1), fit_excitation_seeds=(0,), fit_seconds=30.0,
                                    test_episodes=1, test_seconds=60.0, env_id=ENV_ID_V0),
}
DEFAULT_BENCHMARK = "bench-v2"
# As-built arms that no benchmark runs (theirs count from 0): where the benchmark scripts choose a detector's
# settings and probe ideas, so that no test score ever chooses them.
TUNING_ARMS = tuple(range(900, 906))


def tuning_spec(arm_seeds: tuple[int, ...] = TUNING_ARMS) -> BenchmarkSpec:
    """bench-v2's protocol (the paper tier, its pushes, its observable headline) on ``arm_seeds``, no tier map."""
    return replace(BENCHMARKS["bench-v2"], arm_seeds=tuple(arm_seeds), tier_arms=())
