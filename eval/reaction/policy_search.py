"""Learn a baseline's own constants from training episodes: a structured policy search beside the SB3 agents.

The residual SAC and PPO agents lose to their bases: their critic, from a few hundred episodes whose returns spread
by 1.5-2, does not resolve gains of about 0.1 (README, *Collision reaction*). A baseline family has a handful of
constants (``admittance``: its damping and dead band; every baseline: the contact-over level and hold time, the
return speed and the estimate's filter). On a fixed set of training episodes (common random numbers: two sets of
constants meet the same contacts) the mean return is a deterministic function of them, which scipy's Nelder-Mead
climbs without a critic. The constants are searched as log-factors of their defaults, from the defaults, each within
a factor ``MAX_FACTOR``; the result is the best point evaluated, so it never trains below the defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from scipy.optimize import minimize

from eval.reaction.episodes import run_episode
from gmmcd_env.policies import reaction
from gmmcd_env.policies.reaction import BASELINES, ReactionPolicy

PHASE_CONSTANTS = {"level": reaction.CONTACT_OVER_LEVEL, "over_seconds": reaction.CONTACT_OVER_SECONDS,
                   "return_speed": reaction.RETURN_SPEED, "time_constant": reaction.ESTIMATE_TIME_CONSTANT}
FAMILY_CONSTANTS = {  # each searchable family's own constants and their defaults; every one has the phases' too
    "admittance": {"damping": reaction.ADMITTANCE_DAMPING, "dead_band": reaction.CONTACT_OVER_LEVEL},
    "float": {"stiffness": reaction.FLOAT_STIFFNESS, "damping": reaction.FLOAT_DAMPING},
    "stop": {},
}
MAX_FACTOR = 20.0  # no constant leaves [default / 20, default x 20]
INITIAL_STEP = 0.5  # the first simplex moves each constant by a factor e^0.5 = 1.65 in turn


def defaults(family: str) -> dict[str, float]:
    """The family's searchable constants at their registered values."""
    if family not in FAMILY_CONSTANTS:
        raise ValueError(f"family: expected one of {sorted(FAMILY_CONSTANTS)}, got {family!r}")
    return {**FAMILY_CONSTANTS[family], **PHASE_CONSTANTS}


def constants(family: str, log_factors: np.ndarray) -> dict[str, float]:
    """The family's constants at ``log_factors`` of their defaults (0: the defaults), each within ``MAX_FACTOR``."""
    values = defaults(family)
    log_factors = np.asarray(log_factors, dtype=float)
    if log_factors.shape != (len(values),):
        raise ValueError(f"log_factors: expected {len(values)} values ({list(values)}), got shape {log_factors.shape}")
    factors = np.exp(np.clip(log_factors, -np.log(MAX_FACTOR), np.log(MAX_FACTOR)))
    return {name: float(value * factor) for (name, value), factor in zip(values.items(), factors)}


def build(env: gym.Env, family: str, values: dict[str, float] | None = None) -> ReactionPolicy:
    """The family's baseline on ``env`` with ``values`` for its constants (None: the defaults)."""
    defaults(family)
    return BASELINES[family](env, **(values or {}))


def mean_return(env: gym.Env, family: str, values: dict[str, float] | None, seeds: list[int]) -> float:
    """The family's mean return with ``values`` over the episodes of ``seeds``."""
    policy = build(env, family, values)
    return float(np.mean([run_episode(env, policy, seed)[0]["return"] for seed in seeds]))


@dataclass(frozen=True)
class SearchResult:
    """The learnt constants, the training return at the defaults and at them, and every point's return in order."""

    family: str
    constants: dict[str, float]
    default_return: float
    learnt_return: float
    returns: tuple[float, ...]


def search(env: gym.Env, family: str, seeds: list[int], evaluations: int = 40) -> SearchResult:
    """Nelder-Mead over the family's constants, maximising the mean return on the episodes of ``seeds``, within
    ``evaluations`` evaluations of it (the defaults are the first)."""
    if evaluations < 1 or not seeds:
        raise ValueError(f"search: need at least one evaluation and one seed, got {evaluations} and {len(seeds)}")
    trace: list[tuple[float, np.ndarray]] = []

    def objective(x: np.ndarray) -> float:
        trace.append((mean_return(env, family, constants(family, x), seeds), np.array(x, dtype=float)))
        return -trace[-1][0]

    start = np.zeros(len(defaults(family)))
    simplex = np.vstack([start, start + INITIAL_STEP * np.eye(len(start))])
    minimize(objective, start, method="Nelder-Mead",
             options={"maxfev": evaluations, "initial_simplex": simplex, "xatol": 0.05, "fatol": 0.01})
    best, x = max(trace, key=lambda point: point[0])
    return SearchResult(family, constants(family, x), trace[0][0], best, tuple(r for r, _ in trace))
