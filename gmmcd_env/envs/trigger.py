"""What starts the react task's reaction window: the ground truth, or a detector's first alarm.

A real arm's reaction starts when its detector fires, so the react task starts there too. Its
``trigger`` argument is

- ``"truth"``: the ground truth (the contact force above the collision threshold);
- a fitted detector: anything with ``reset()``, ``update(obs, info) -> score`` and ``threshold_`` (every
  ``detectors.Detector`` fitted on collision-free data); each env takes its own copy;
- a detector's name (a ``detectors.REGISTRY`` name such as the default ``"GMM"``, or
  ``package.module:Class``): fitted on this arm's collision-free excitation data. The simulator fits no
  detector itself: the fitting function is the one the ``gmmcd_env.triggers`` entry point (named
  ``fit``) of an installed package provides; gmmcd's own is ``eval.triggers:fitted_trigger``, which
  caches the fit on disk.
"""

from __future__ import annotations

import copy
from importlib.metadata import entry_points
from typing import Any

TRUTH = "truth"  # the ground truth as the trigger: the contact force above the collision threshold
ENTRY_POINT_GROUP = "gmmcd_env.triggers"
# The arguments of the arm's env that shape its excitation rollout (the task's own ones do not).
ARM_ARGUMENTS = ("arm_seed", "model_error_scale", "fidelity", "physics_substeps", "controller_gains", "observer_gain",
                 "sensing", "drive", "friction_scale", "model_armature", "tier", "current_loop_hz")
# (not ``payload``: a load the arm picks up after its detectors were fitted, so the trigger is fitted without it)


def is_fitted_detector(trigger: Any) -> bool:
    """Whether ``trigger`` acts as a fitted online detector (``reset``, ``update`` and ``threshold_``)."""
    return callable(getattr(trigger, "reset", None)) and callable(getattr(trigger, "update", None)) \
        and hasattr(trigger, "threshold_")


def resolve_trigger(trigger: Any, env_id: str, arm: dict[str, Any]) -> Any | None:
    """The online detector an env of the arm made with ``arm`` (``ARM_ARGUMENTS``) on the monitor id
    ``env_id`` triggers on (a fresh copy), or None for the ground truth."""
    if isinstance(trigger, str):
        if trigger == TRUTH:
            return None
        found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == "fit"]
        if not found:
            raise ValueError(f"trigger {trigger!r}: no package provides the {ENTRY_POINT_GROUP!r} entry point that "
                             "fits a named detector (reinstall gmmcd: pip install -e .); pass a fitted detector or "
                             f"{TRUTH!r} instead")
        fitted = found[0].load()(trigger, env_id, arm)
        if not is_fitted_detector(fitted):
            raise ValueError(f"trigger {trigger!r}: the {ENTRY_POINT_GROUP!r} entry point returned {fitted!r}, not a "
                             "fitted detector (with reset, update and threshold_)")
        return copy.deepcopy(fitted)
    if is_fitted_detector(trigger):
        return copy.deepcopy(trigger)
    raise ValueError(f"trigger: expected {TRUTH!r}, a detector's name or a fitted detector (with reset, update and "
                     f"threshold_), got {trigger!r}")
