"""Pluggable collision detectors: the paper's baselines and GMM, and the registry the leaderboard uses.

A user's own detector plugs in by dotted path: ``load_detector("mypkg.module:MyDetector")``, or
``gmmcd leaderboard --detector mypkg.module:MyDetector``.
"""

from __future__ import annotations

import importlib

from detectors.adaptive import AdaptiveGMM
from detectors.base import Detector, joint_indices, sample_scores
from detectors.evidence import GMRCusum
from detectors.free_decay import FreeDecayLowPassedGMM, FreeDecayRelease
from detectors.gmm import GMMCV, GMMBic, GMMDetector, bic_elbow
from detectors.gmr import GMRDetector
from detectors.release import FastRelease
from detectors.residual import IdentifiedFriction, NominalFriction, TotalResidual
from detectors.smoothed import LowPassed, LowPassedAdaptiveGMM, LowPassedGMM, LowPassedIDf, LowPassedTR
from detectors.supervised import BoostedClassifier

REGISTRY: dict[str, type[Detector]] = {
    "TR": TotalResidual,
    "Nom-f": NominalFriction,
    "ID-f": IdentifiedFriction,
    "GMM": GMMDetector,
    "GMM-bic": GMMBic,
    "GMM-cv": GMMCV,
    "TR-lp": LowPassedTR,
    "ID-f-lp": LowPassedIDf,
    "GMM-lp": LowPassedGMM,
    "GMR": GMRDetector,
    "GMR-cusum": GMRCusum,
    "GMM-lp-adapt": LowPassedAdaptiveGMM,
    "GMM-lp-release": FastRelease,
    "GMM-lp-decay": FreeDecayRelease,
}

# The "supervised" track: detectors that learn from labelled pushed runs, which a benchmark gives only where it says
# so (``labelled_episodes``); REGISTRY's detectors learn from collision-free data alone.
SUPERVISED_REGISTRY: dict[str, type[Detector]] = {
    "GB-sup": BoostedClassifier,
}

TRACKS = ("paper", "unsupervised", "supervised")


def load_detector(spec: str) -> tuple[str, Detector]:
    """(name, default instance) for a name of REGISTRY or SUPERVISED_REGISTRY, or a ``package.module:ClassName``
    path."""
    registered = {**REGISTRY, **SUPERVISED_REGISTRY}
    if spec in registered:
        return spec, registered[spec]()
    if ":" not in spec:
        raise ValueError(f"detector: {spec!r} is neither a registered name ({sorted(registered)}) "
                         "nor a 'package.module:ClassName' path")
    module_name, _, class_name = spec.partition(":")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"detector: cannot load {spec!r}: {err}") from err
    if not (isinstance(cls, type) and callable(getattr(cls, "fit", None))
            and any(callable(getattr(cls, m, None)) for m in ("score_samples", "score"))):
        raise ValueError(f"detector: {spec!r} is not a detector class (it needs fit and score_samples)")
    track = getattr(cls, "track", None)
    if track not in TRACKS:
        raise ValueError(f"detector: {spec!r} must set track to one of {TRACKS}, got {track!r}")
    return class_name, cls()


__all__ = ["GMMCV", "REGISTRY", "SUPERVISED_REGISTRY", "TRACKS", "AdaptiveGMM", "BoostedClassifier", "Detector",
           "FastRelease", "FreeDecayLowPassedGMM", "FreeDecayRelease", "GMMBic", "GMMDetector", "GMRCusum",
           "GMRDetector", "IdentifiedFriction", "LowPassed", "LowPassedAdaptiveGMM", "LowPassedGMM", "LowPassedIDf",
           "LowPassedTR", "NominalFriction", "TotalResidual", "bic_elbow", "joint_indices", "load_detector",
           "sample_scores"]
