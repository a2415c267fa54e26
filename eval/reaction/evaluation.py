"""Compare reaction policies on the react task: the baselines and any saved agents, on fixed seeds.

Every policy meets the same contacts (scenario and seed fix the arm's motion, the contact and the
trigger), so policies are compared by paired differences over seeds. The summary follows the
reliable-evaluation practice for RL results (Agarwal et al., "Deep reinforcement learning at the edge
of the statistical precipice", NeurIPS 2021; the ``rliable`` package): the interquartile mean over
episodes with a stratified-bootstrap CI, per scenario.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from eval.parallel import parallel_map
from eval.reaction.aggregates import improvement_probability, interquartile_mean
from eval.reaction.episodes import run_episode
from eval.stats import CONFIDENCE, mean_ci
from gmmcd_env.envs.registration import REACT_ENV_ID
from gmmcd_env.policies.reaction import BASELINES
from gmmcd_env.tasks.contacts import SCENARIOS

COLUMNS = ["policy", "scenario", "arm_seed", "seed", "train_seed", "return", "success", "peak_force_n", "impulse_ns",
           "contact_s", "recovery_error_rad", "reactions", "reactions_after_withdrawal", "force_at_trigger_n",
           "trigger_delay_s", "triggered", "withdrawn", "link"]
SUMMARY_METRICS = {"return": "return", "peak_force_n": "peak force (N)", "impulse_ns": "impulse (N s)",
                   "recovery_error_rad": "recovery error (rad)"}
COMPARED = ("return", "peak_force_n", "impulse_ns")  # the interval plot's rows
RLIABLE_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


@dataclass(frozen=True)
class PolicySpec:
    """A policy to evaluate: a baseline by name, or a saved agent by directory (several directories under one
    name pool their training seeds)."""

    name: str
    agent: str | None = None  # directory written by ``gmmcd train-reaction``

    def build(self, env: gym.Env):
        if self.agent is None:
            return BASELINES[self.name](env)
        from eval.reaction.training import Agent

        return Agent(self.agent, env)

    def scenarios(self, scenarios: tuple[str, ...]) -> tuple[str, ...]:
        """Where it is evaluated: a baseline everywhere, an agent on the scenario it was trained on."""
        if self.agent is None:
            return scenarios
        from eval.reaction.training import load_config

        trained = load_config(self.agent)[0].scenario
        return (trained,) if trained in scenarios else ()


@dataclass(frozen=True)
class ReactionProtocol:
    """Which scenarios, arms and episode seeds, on which env."""

    scenarios: tuple[str, ...] = SCENARIOS
    seeds: tuple[int, ...] = tuple(range(1000, 1030))
    arm_seeds: tuple[int, ...] = (0,)
    env_id: str = REACT_ENV_ID
    env: dict[str, Any] = field(default_factory=dict)  # react-task arguments but the arm (trigger, tier, ...)

    def __post_init__(self) -> None:
        unknown = [s for s in self.scenarios if s not in SCENARIOS]
        if unknown or not self.scenarios:
            raise ValueError(f"scenarios: expected some of {SCENARIOS}, got {list(self.scenarios)}")
        if not self.seeds:
            raise ValueError("seeds: need at least one episode seed")
        if not self.arm_seeds:
            raise ValueError("arm_seeds: need at least one arm")
        if "arm_seed" in self.env:
            raise ValueError("env: give the arms as arm_seeds, not env['arm_seed']")

    def make_env(self, scenario: str, arm_seed: int) -> gym.Env:
        return gym.make(self.env_id, reaction=scenario, arm_seed=arm_seed, **self.env)


def _evaluate_one(protocol: ReactionProtocol, scenario: str, arm_seed: int,
                  spec: PolicySpec) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Every seed of one scenario and arm under one policy (a worker's share)."""
    import torch  # one thread per worker: the workers already fill the cores

    torch.set_num_threads(1)
    env = protocol.make_env(scenario, arm_seed)
    policy = spec.build(env)
    train_seed = policy.config.seed if spec.agent is not None else np.nan
    rows, trace = [], None
    for i, seed in enumerate(protocol.seeds):
        first = i == 0 and arm_seed == protocol.arm_seeds[0]  # each scenario's first episode, for the force plot
        figures, episode_trace = run_episode(env, policy, seed, trace=first)
        rows.append({"policy": spec.name, "scenario": scenario, "arm_seed": arm_seed, "seed": seed,
                     "train_seed": train_seed, **figures})
        if episode_trace is not None:
            trace = episode_trace.assign(policy=spec.name, scenario=scenario, arm_seed=arm_seed, seed=seed)
    env.close()
    return pd.DataFrame(rows)[COLUMNS], trace


def evaluate_policies(policies: list[PolicySpec], protocol: ReactionProtocol, jobs: int = 0,
                      progress: Callable[[int], None] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One row per policy, scenario, arm and seed (``COLUMNS``), and the force traces, in ``jobs`` processes.
    An agent meets only the scenario it was trained on."""
    if not policies:
        raise ValueError("policies: need at least one")
    for arm_seed in protocol.arm_seeds:  # fit each arm's trigger once, here, rather than in every worker at once
        protocol.make_env(protocol.scenarios[0], arm_seed).close()
    tasks = [(protocol, scenario, arm_seed, spec) for spec in policies for scenario in spec.scenarios(protocol.scenarios)
             for arm_seed in protocol.arm_seeds]
    if not tasks:
        raise ValueError(f"policies: none is evaluated on {list(protocol.scenarios)} (agents meet only their own scenario)")
    results = parallel_map(_evaluate_one, tasks, jobs=jobs, progress=progress)  # workers die with the parent
    frame = pd.concat([r for r, _ in results], ignore_index=True)
    traces = {}
    for _, trace in results:  # one line per policy name and scenario (pooled agents: their first training seed)
        if trace is not None:
            traces.setdefault((trace["policy"].iloc[0], trace["scenario"].iloc[0]), trace)
    return frame, (pd.concat(traces.values(), ignore_index=True) if traces else pd.DataFrame())


def score_matrix(group: pd.DataFrame, metric: str) -> np.ndarray:
    """rliable's layout of one policy's ``metric`` in one scenario: runs (training seed x episode seed) x tasks (arms).
    The stratified bootstrap then resamples training seeds and episodes within each arm (a baseline has one
    training seed)."""
    runs = group.assign(run=group["train_seed"].fillna(-1))
    matrix = runs.pivot_table(index=["run", "seed"], columns="arm_seed", values=metric, aggfunc="first")
    if matrix.isna().any().any():
        raise ValueError(f"{metric}: some run lacks some arm; rliable needs every training seed and episode on every arm")
    return matrix.to_numpy(dtype=float)


def interval_estimates(scores: dict[str, Any], aggregate: Callable[..., np.ndarray]) -> tuple[dict, dict]:
    """rliable's point estimates and 95 % stratified-bootstrap CIs of ``aggregate`` on each entry of ``scores``, the
    same on every run: rliable's bootstraps draw their resamples from numpy's global generator (``np.random.choice``
    in ``update_indices``; the ``random_state`` it takes reaches only arch's generator, which they never use), so the
    draws run on that generator seeded with ``BOOTSTRAP_SEED``, and its state is put back afterwards."""
    from rliable import library

    state = np.random.get_state()  # noqa: NPY002 (rliable draws from the legacy global generator)
    np.random.seed(BOOTSTRAP_SEED)  # noqa: NPY002
    try:
        with warnings.catch_warnings():  # arch's bootstrap warns on resamples with ties
            warnings.simplefilter("ignore")
            return library.get_interval_estimates(scores, aggregate, reps=RLIABLE_RESAMPLES,
                                                  confidence_interval_size=CONFIDENCE)
    finally:
        np.random.set_state(state)  # noqa: NPY002


def iqm_intervals(frame: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per scenario and policy: the interquartile mean of ``metric`` over training seeds x episodes x arms and its
    95 % stratified-bootstrap CI (rliable)."""
    rows = []
    for scenario, group in frame.groupby("scenario", sort=False):
        scores = {policy: score_matrix(g, metric) for policy, g in group.groupby("policy", sort=False)}
        point, interval = interval_estimates(scores, lambda x: np.array([interquartile_mean(x)]))
        for policy in scores:
            rows.append({"scenario": scenario, "policy": policy, "metric": metric, "iqm": float(point[policy][0]),
                         "ci_low": float(interval[policy][0, 0]), "ci_high": float(interval[policy][1, 0])})
    return pd.DataFrame(rows)


def probability_of_improvement(frame: pd.DataFrame, scenario: str, x: str, y: str, metric: str = "return") -> dict:
    """rliable's probability that ``x`` scores higher than ``y`` in ``metric`` (a run of one against a run of the
    other on the same arm, averaged over arms), with its 95 % stratified-bootstrap CI."""
    sub = frame[frame["scenario"] == scenario]
    pair = (score_matrix(sub[sub["policy"] == x], metric), score_matrix(sub[sub["policy"] == y], metric))
    point, interval = interval_estimates({"pair": pair}, lambda a, b: np.array([improvement_probability(a, b)]))
    return {"scenario": scenario, "x": x, "y": y, "metric": metric, "probability": float(point["pair"][0]),
            "ci_low": float(interval["pair"][0, 0]), "ci_high": float(interval["pair"][1, 0])}


def paired_difference(frame: pd.DataFrame, scenario: str, a: str, b: str, metric: str, role: str = "") -> dict[str, Any]:
    """Mean over episodes (arm, seed) of ``a - b`` in ``metric`` (each policy's episode averaged over its
    training seeds), with its 95 % bootstrap CI."""
    sub = frame[frame["scenario"] == scenario]
    per_episode = sub.groupby(["policy", "arm_seed", "seed"])[metric].mean().unstack("policy")[[a, b]].dropna()
    mean, low, high = mean_ci((per_episode[a] - per_episode[b]).to_numpy(dtype=float))
    return {"scenario": scenario, "role": role, "a": a, "b": b, "metric": metric, "mean_diff": mean, "ci_low": low,
            "ci_high": high, "episodes": len(per_episode)}


def best_baselines(frame: pd.DataFrame, scenario: str) -> dict[str, str]:
    """The scenario's best baselines other than ``ignore``: by mean peak force (``peak``), by success (``success``)
    and by mean return (``return``, what an agent is measured against)."""
    sub = frame[(frame["scenario"] == scenario) & frame["policy"].isin(BASELINES) & (frame["policy"] != "ignore")]
    means = sub.groupby("policy")[["peak_force_n", "success", "return"]].mean()
    return {"peak": means["peak_force_n"].idxmin(), "success": means["success"].idxmax(),
            "return": means["return"].idxmax()}


def comparisons(frame: pd.DataFrame, agents: list[str]) -> pd.DataFrame:
    """Per scenario, paired over episodes: the best baselines against ``ignore`` (peak force, impulse, success), and
    every agent against the best baseline by return (return, peak force, impulse, success) and against ``stop``
    (peak force)."""
    rows = []
    for scenario in frame["scenario"].unique():
        present = set(frame.loc[frame["scenario"] == scenario, "policy"])
        best = best_baselines(frame, scenario)
        pairs = []
        if "ignore" in present:
            pairs += [(best["peak"], "ignore", metric, "best baseline by peak force vs ignore")
                      for metric in ("peak_force_n", "impulse_ns")]
            pairs.append((best["success"], "ignore", "success", "best baseline by success vs ignore"))
        for agent in (a for a in agents if a in present):
            pairs += [(agent, best["return"], metric, "agent vs best baseline by return")
                      for metric in ("return", "peak_force_n", "impulse_ns", "success")]
            if "stop" in present:
                pairs.append((agent, "stop", "peak_force_n", "agent vs stop"))
        rows += [paired_difference(frame, scenario, a, b, metric, role) for a, b, metric, role in pairs]
    return pd.DataFrame(rows)


def improvements(frame: pd.DataFrame, agents: list[str]) -> pd.DataFrame:
    """Per scenario, each agent's probability of improvement in return over the best baseline by return."""
    rows = []
    for scenario in frame["scenario"].unique():
        present = set(frame.loc[frame["scenario"] == scenario, "policy"])
        best = best_baselines(frame, scenario)["return"]
        rows += [probability_of_improvement(frame, scenario, agent, best) for agent in agents if agent in present]
    return pd.DataFrame(rows, columns=["scenario", "x", "y", "metric", "probability", "ci_low", "ci_high"])


def verdict(low: float, high: float) -> str:
    if not (np.isfinite(low) and np.isfinite(high)):
        return "too few seeds for a CI"
    return "not distinguishable" if low <= 0 <= high else ("a lower" if high < 0 else "a higher")


METRIC_LABELS = {**SUMMARY_METRICS, "success": "success (share of episodes)"}


def summary_markdown(frame: pd.DataFrame, intervals: pd.DataFrame, paired: pd.DataFrame, improved: pd.DataFrame,
                     notes: list[str]) -> str:
    """The Markdown summary: per scenario, each policy's IQM [95 % CI] and success rate, then the paired
    comparisons and the agents' probabilities of improvement."""
    lines = ["# Reaction evaluation", "", *notes, ""]
    for scenario in frame["scenario"].unique():
        lines += [f"## {scenario}", "", "| policy | " + " | ".join(f"{label} IQM [95 % CI]" for label in
                                                                     SUMMARY_METRICS.values()) + " | success |",
                  "|---|" + "---|" * (len(SUMMARY_METRICS) + 1)]
        sub = intervals[intervals["scenario"] == scenario]
        for policy in frame.loc[frame["scenario"] == scenario, "policy"].unique():
            cells = []
            for metric in SUMMARY_METRICS:
                r = sub[(sub["policy"] == policy) & (sub["metric"] == metric)].iloc[0]
                cells.append(f"{r.iqm:.3g} [{r.ci_low:.3g}, {r.ci_high:.3g}]")
            success = frame[(frame["scenario"] == scenario) & (frame["policy"] == policy)]["success"].mean()
            lines.append(f"| {policy} | " + " | ".join(cells) + f" | {100 * success:.0f} % |")
        lines.append("")
        for r in paired[paired["scenario"] == scenario].itertuples():
            label = METRIC_LABELS[r.metric]
            said = verdict(r.ci_low, r.ci_high)
            lines.append(f"- {r.a} - {r.b}, {label}: {r.mean_diff:+.3g} [{r.ci_low:+.3g}, {r.ci_high:+.3g}] over "
                         f"{r.episodes} episodes: {said}" + (f" {label.split(' (')[0]}" if said.startswith("a ") else ""))
        for r in improved[improved["scenario"] == scenario].itertuples():
            lines.append(f"- P({r.x} > {r.y}) in return: {r.probability:.2f} [{r.ci_low:.2f}, {r.ci_high:.2f}]"
                         + (" (above 0.5)" if r.ci_low > 0.5 else " (not above 0.5)"))
        lines.append("")
    return "\n".join(lines)


def plot_traces(traces: pd.DataFrame, frame: pd.DataFrame, path: str | Path) -> Path:
    """Contact force over the reaction window in each scenario's first episode: ``ignore``, the best baseline by
    return and every agent trained on the scenario (one panel per scenario)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(traces["scenario"].unique())
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.2 * len(scenarios), 3.4), layout="constrained",
                             squeeze=False)
    for ax, scenario in zip(axes[0], scenarios):
        sub = traces[traces["scenario"] == scenario]
        best = best_baselines(frame, scenario)["return"]
        shown = ["ignore", best, *(p for p in sub["policy"].unique() if p not in BASELINES)]
        for policy in dict.fromkeys(shown):
            g = sub[sub["policy"] == policy]
            if not g.empty:
                label = f"{policy} (best baseline by return)" if policy == best else policy
                ax.plot(g["t"], g["contact_force_n"], label=label, lw=1.4)
        ax.set(xlabel="time since the trigger (s)", ylabel="contact force (N)",
               title=f"{scenario}: seed {sub['seed'].iloc[0]}, arm {sub['arm_seed'].iloc[0]}")
        ax.legend(fontsize=8, frameon=False)
        ax.grid(alpha=0.3)
    fig.suptitle("Contact force under the agent, the best baseline and ignore (the same contact for each)")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


def plot_intervals(intervals: pd.DataFrame, path: str | Path) -> Path:
    """IQM and 95 % CI of peak force and impulse, per scenario and policy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(intervals["scenario"].unique())
    fig, axes = plt.subplots(len(COMPARED), len(scenarios), figsize=(3.4 * len(scenarios), 2.2 * len(COMPARED) + 0.6),
                             layout="constrained", squeeze=False)
    for row, metric in enumerate(COMPARED):
        for col, scenario in enumerate(scenarios):
            ax = axes[row, col]
            sub = intervals[(intervals["scenario"] == scenario) & (intervals["metric"] == metric)]
            y = np.arange(len(sub))
            ax.errorbar(sub["iqm"], y, xerr=[sub["iqm"] - sub["ci_low"], sub["ci_high"] - sub["iqm"]], fmt="o",
                        capsize=3, color="tab:blue")
            ax.set_yticks(y, sub["policy"])
            ax.invert_yaxis()
            ax.set_xlabel(SUMMARY_METRICS[metric])
            ax.grid(axis="x", alpha=0.3)
            if row == 0:
                ax.set_title(scenario)
    fig.suptitle("Interquartile mean over seeds, 95 % stratified-bootstrap CI")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)
