"""The react task's trigger: a detector fitted on the arm's own collision-free excitation data.

A real arm's reaction starts when its detector fires, so the reaction task starts there too. The
detector is fitted once per configuration of the arm (every argument that shapes its excitation
rollout, plus the simulator's fingerprint and the detector's parameters) and cached on disk, so that
every env of that arm, in any process, reuses it.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import tempfile
import warnings
from pathlib import Path
from typing import Any

from gmmcd_env.fingerprint import plain, simulator_fingerprint
from gmmcd_env.registration import ENV_IDS

TRUTH = "truth"  # the ground truth as the trigger: f_ext above the collision threshold
FIT_SECONDS = 30.0  # one and a half periods of one excitation trajectory, as bench-v1-quick fits on
# The arguments of the arm's env that shape its excitation rollout (the task's own ones do not).
ARM_ARGUMENTS = ("arm_seed", "model_error_scale", "fidelity", "physics_substeps", "controller_gains", "observer_gain",
                 "sensing", "drive", "friction_scale", "model_armature")
_FITTED: dict[str, Any] = {}  # this process's triggers, by cache key


def trigger_cache() -> Path:
    """``$GMMCD_CACHE/triggers``, or the user cache directory's."""
    root = Path(os.environ["GMMCD_CACHE"]) if "GMMCD_CACHE" in os.environ else (
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "gmmcd")
    return root / "triggers"


def fitted_trigger(name: str, version: int, arm: dict[str, Any]):
    """The detector ``name`` (a ``detectors.REGISTRY`` name or ``package.module:Class``), fitted on one
    ``FIT_SECONDS`` excitation rollout of the arm made with ``arm`` (``ARM_ARGUMENTS``) on env ``version``."""
    from detectors import load_detector  # detectors import gmmcd_env: imported when a trigger is wanted
    from gmmcd_env.dataset import collect
    from gmmcd_env.env import resolved_arguments

    label, detector = load_detector(name)
    env_id = ENV_IDS[version]
    run = {**arm, "trajectory": "excitation", "pushes": False, "excitation_seed": 0, "episode_seconds": FIT_SECONDS}
    key_data = {"detector": label, "class": f"{type(detector).__module__}.{type(detector).__qualname__}",
                "params": plain(detector.get_params()), "arguments": plain(resolved_arguments(env_id, **run)),
                "simulator": simulator_fingerprint()}
    key = hashlib.sha256(json.dumps(key_data, sort_keys=True, default=repr).encode()).hexdigest()[:24]
    if key in _FITTED:
        return _FITTED[key]
    path = trigger_cache() / f"{key}.pkl"
    fitted = None
    if path.exists():
        try:
            fitted = pickle.loads(path.read_bytes())
        except Exception as error:  # a damaged file: refit
            warnings.warn(f"trigger cache {path} could not be read ({error}); refitting", stacklevel=2)
    if fitted is None:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
            data = collect(episodes=1, seed=0, env_id=env_id, **run)
        fitted = detector.fit(data)
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, delete=False, suffix=".tmp") as handle:
            handle.write(pickle.dumps(fitted))
        os.replace(handle.name, path)  # whole or absent, never half-written
    _FITTED[key] = fitted
    return fitted
