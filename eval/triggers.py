"""The react task's default trigger: a detector fitted on the arm's own collision-free excitation data.

``gmmcd_env`` finds this function through its ``gmmcd_env.triggers`` entry point (see
``gmmcd_env.envs.trigger``), so the simulator never imports a detector. The detector is fitted once
per configuration of the arm (every argument that shapes its excitation rollout, the simulator's
fingerprint, the detector's parameters and code) and cached on disk (``eval.cache_dirs``), so that every
env of that arm, in any process, reuses it.
"""

from __future__ import annotations

import functools
import hashlib
import json
import warnings
from pathlib import Path
from typing import Any

from detectors import load_detector
from eval.cache_dirs import trigger_cache
from eval.scoring.fingerprint import detector_classes, scoring_digest
from gmmcd_env.data.dataset import collect
from gmmcd_env.envs.arguments import resolved_arguments
from gmmcd_env.envs.trigger import is_fitted_detector
from gmmcd_env.utils.files import read_checksummed_pickle, write_checksummed_pickle
from gmmcd_env.utils.fingerprint import plain, simulator_fingerprint

FIT_SECONDS = 30.0  # one and a half periods of one excitation trajectory, as bench-v1-quick fits on
FIT_EPISODES, FIT_SEED = 1, 0  # one episode, from reset(seed=0)
_FITTED: dict[str, Any] = {}  # this process's triggers, by cache key


def fit_run(arm: dict[str, Any]) -> dict[str, Any]:
    """The env arguments of the collision-free excitation rollout a trigger of the arm ``arm`` is fitted on."""
    return {**arm, "trajectory": "excitation", "pushes": False, "excitation_seed": 0, "episode_seconds": FIT_SECONDS}


@functools.cache
def _own_digest() -> str:
    """SHA-256 of this module: how a trigger is fitted is part of what a cached one is."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


def trigger_key(name: str, detector: Any, env_id: str, arm: dict[str, Any]) -> str:
    """The cache key of detector ``name`` (instance ``detector``) fitted for the arm ``arm`` of ``env_id``."""
    cls = type(detector)
    key_data = {"detector": name, "class": f"{cls.__module__}.{cls.__qualname__}",
                "params": plain(detector.get_params()), "arguments": plain(resolved_arguments(env_id, **fit_run(arm))),
                "episodes": FIT_EPISODES, "seed": FIT_SEED, "simulator": simulator_fingerprint(),
                "code": scoring_digest(*detector_classes(detector)).hex(), "fitting": _own_digest()}
    return hashlib.sha256(json.dumps(key_data, sort_keys=True, default=repr).encode()).hexdigest()[:24]


def fitted_trigger(name: str, env_id: str, arm: dict[str, Any]):
    """The detector ``name`` (a ``detectors.REGISTRY`` name or ``package.module:Class``), fitted on one
    ``FIT_SECONDS`` excitation rollout of the arm made with ``arm`` on the monitor id ``env_id``."""
    label, detector = load_detector(name)
    key = trigger_key(label, detector, env_id, arm)
    if key in _FITTED:
        return _FITTED[key]
    path = trigger_cache() / f"{key}.pkl"
    fitted = None
    if path.exists():
        try:
            fitted = read_checksummed_pickle(path)
            if not is_fitted_detector(fitted):
                raise ValueError("holds no fitted detector")
        except Exception as error:  # a damaged or foreign file (unpickling raises many kinds): refit
            fitted = None
            warnings.warn(f"trigger cache {path} could not be read ({error}); refitting", stacklevel=2)
    if fitted is None:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
            data = collect(episodes=FIT_EPISODES, seed=FIT_SEED, env_id=env_id, **fit_run(arm))
        fitted = detector.fit(data)
        write_checksummed_pickle(path, fitted)
    _FITTED[key] = fitted
    return fitted
