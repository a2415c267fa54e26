"""Where the time goes: a control step of the env, a rollout for ``collect``, and one arm's fitting and scoring.

    python benchmarks/profile_steps.py [--env gmmcd_env/LowCostArm-v1] [--steps 20000] [--benchmark bench-v2]

Profiles with pyinstrument (a sampling profiler: no per-call overhead) and sums the time of each sampled stack into
the innermost component it passes through, so every sample counts once, where its work was done. Prints Markdown
tables: the share of each component in the wall time of (1) ``steps`` control steps of ``env.step``, (2) ``collect``
of the same length, and (3) fitting and scoring the registered detectors on the benchmark's first arm (its rollouts
are simulated into a temporary cache first, outside the profile).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import gymnasium as gym
from pyinstrument import Profiler

import gmmcd_env
from gmmcd_env.core.constants import CONTROL_DT

# (component, function names, file fragments): a frame belongs to the first component whose function name and
# file both match (an empty file fragment matches any file).
STEP_COMPONENTS = [
    ("PyBullet (stepSimulation, joint states, motors)", ("stepSimulation", "getJointStates", "setJointMotorControlArray",
                                                         "applyExternalForce"), ""),
    ("drive trains: Pinocchio M^-1, h(q, qd)", ("computeMinverse", "nonLinearEffects"), ""),
    ("drive trains: compiled integration", ("_integrate", "step"), "drive"),
    ("nominal model: Pinocchio M, C, g", ("terms",), "dynamics"),
    ("push geometry: Pinocchio point kinematics", ("point_frame", "link_placement"), "dynamics"),
    ("controller", ("torque", "tracking_command", "impedance_command"), "controller"),
    ("observer", ("update",), "observer"),
    ("actuators (current loop)", ("step",), "actuator"),
    ("encoders and velocity filter", ("read", "update", "measure"), "sensing"),
    ("cable", ("torque",), "cable"),
    ("pushes (force, timing)", ("_push_force", "_push_during", "_push_geometry", "_ground_truth", "magnitude"), ""),
    ("reference (motion sampling)", ("_sample_reference", "_use_stretch", "prepare"), ""),
    ("observation and info", ("_observation", "_info"), "monitor"),
    ("env glue: step, control step, hardware (Python)", ("step", "_control_step", "_command", "_external_force",
                                                         "measure", "_check_action", "_check_can_step"), "gmmcd_env"),
    ("recording (collect: arrays, DataFrame)", ("record", "rollout", "frame_of", "DataFrame", "concat"), ""),
    ("Gymnasium wrappers", ("step",), "gymnasium"),
]
# Fitting: the first three are contexts, which keep every frame below them (their own EM fits included), so that the
# mixtures fitted for GMM-cv's folds, on low-passed signals and for GMM-lp-release's fast part are told apart from the
# candidates on (qd, r) the other GMM rows share.
CONTEXTS = ("GMM-cv's held-out folds", "GMM-lp-release: its fast part's fits (15 ms), its units",
            "low-passed GMMs' fits (50 ms: GMM-lp, GMM-lp-adapt)")
FIT_COMPONENTS = [
    (CONTEXTS[0], ("_held_out_loglik",), "gmm"),
    (CONTEXTS[1], ("FastRelease.fit",), "release"),
    (CONTEXTS[2], ("LowPassedGMM.fit", "LowPassedAdaptiveGMM.fit"), "smoothed"),
    ("GMM fits on (qd, r) (K = 1..8 per joint, shared by GMM, GMM-bic, GMM-cv, GMR, GMR-cusum)",
     ("GaussianMixture.fit", "fit"), "sklearn"),
    ("GMM: BIC of the candidates", ("bic",), "sklearn"),
    ("ID-f: friction identification (least squares)", ("_identify",), "residual"),
    ("scoring: detector scores on the test runs", ("score_samples", "joint_scores", "sample_scores", "_joint_scores"), ""),
    ("scoring: events, ROC, headline", ("events_of", "_headline_rows", "roc", "thin"), ""),
    ("loading the rollouts (parquet)", ("load", "read_parquet"), ""),
]


def component_shares(profiler: Profiler, components) -> tuple[dict[str, float], float]:
    """Seconds per component (the innermost matching frame of each sample's stack, or the outermost context) and the
    total."""
    totals: dict[str, float] = defaultdict(float)
    root = profiler.last_session.root_frame()

    def visit(frame, owner: str | None) -> None:
        for label, names, file in ([] if owner in CONTEXTS else components):
            name = f"{frame.class_name}.{frame.function}" if frame.class_name else (frame.function or "")
            if any(name == n or name.endswith("." + n) for n in names) and file in (frame.file_path or ""):
                owner = label
                break
        self_time = frame.time - sum(child.time for child in frame.children)
        totals[owner or "other Python (env glue, numpy)"] += max(self_time, 0.0)
        for child in frame.children:
            visit(child, owner)

    visit(root, None)
    return dict(totals), root.time


def table(title: str, totals: dict[str, float], total: float, per: float | None = None, unit: str = "") -> str:
    lines = [f"**{title}**", "", "| component | share | " + (f"{unit} |" if per else ""),
             "|---|---:|" + ("---:|" if per else "")]
    for label, seconds in sorted(totals.items(), key=lambda kv: -kv[1]):
        if seconds / total < 0.005:
            continue
        extra = f" {1e6 * seconds / per:.1f} |" if per else ""
        lines.append(f"| {label} | {100 * seconds / total:.1f} % |{extra}")
    return "\n".join(lines)


def profile_steps(env_id: str, steps: int) -> str:
    env = gym.make(env_id, episode_seconds=steps * CONTROL_DT + 1.0)
    env.reset(seed=0)
    for _ in range(500):  # compiled code and the first stretch of reference, outside the profile
        env.step(0)
    profiler = Profiler(interval=0.0002)
    start = time.perf_counter()
    with profiler:
        for _ in range(steps):
            env.step(0)
    wall = time.perf_counter() - start
    env.close()
    totals, total = component_shares(profiler, STEP_COMPONENTS)
    return table(f"{env_id}: {steps} control steps of env.step, {1e6 * wall / steps:.1f} us per step with the "
                 f"profiler on", totals, total, steps, "us per step")


def profile_collect(env_id: str, steps: int) -> str:
    from gmmcd_env.data.dataset import collect

    collect(episodes=1, env_id=env_id, episode_seconds=1.0)  # compiled code warm
    profiler = Profiler(interval=0.0002)
    start = time.perf_counter()
    with profiler:
        collect(episodes=1, env_id=env_id, episode_seconds=steps * CONTROL_DT)
    wall = time.perf_counter() - start
    totals, total = component_shares(profiler, STEP_COMPONENTS)
    return table(f"collect on {env_id}: one {steps * CONTROL_DT:.0f} s episode, {steps * CONTROL_DT / wall:.1f} "
                 "simulated seconds per wall second with the profiler on", totals, total, steps, "us per step")


def profile_fitting(benchmark: str) -> str:
    from detectors import REGISTRY, load_detector
    from eval.bench.leaderboard import _evaluate_arm
    from eval.bench.rollouts import ensure_rollouts
    from eval.bench.specs import BENCHMARKS

    spec = BENCHMARKS[benchmark]
    arm = spec.arms()[0]
    with tempfile.TemporaryDirectory() as cache:
        paths = ensure_rollouts([*arm.fit, *arm.test], Path(cache), jobs=0)
        detectors = [(name, detector, None) for name, detector in (load_detector(n) for n in REGISTRY)]
        profiler = Profiler(interval=0.001)
        start = time.perf_counter()
        with profiler:
            _evaluate_arm(arm, paths, detectors, spec.headline)
        wall = time.perf_counter() - start
    totals, total = component_shares(profiler, FIT_COMPONENTS)
    return table(f"{benchmark}, arm {arm.arm_seed}: fitting and scoring {len(detectors)} detectors, {wall:.1f} s",
                 totals, total)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default=gmmcd_env.ENV_ID)
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--benchmark", default="bench-v2")
    parser.add_argument("--skip-fitting", action="store_true")
    args = parser.parse_args()
    print(profile_steps(args.env, args.steps), "", profile_collect(args.env, args.steps), sep="\n")
    if not args.skip_fitting:
        print("", profile_fitting(args.benchmark), sep="\n")


if __name__ == "__main__":
    main()
