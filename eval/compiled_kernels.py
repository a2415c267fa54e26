"""Compile every numba kernel into numba's on-disk cache ahead of the first real run.

The simulator's and the detectors' kernels are compiled with ``cache=True``: the first process that calls one
compiles it (about 8 s for all of them on one core here) and every later process loads it from numba's cache
(``__pycache__`` beside the source, or numba's user-wide or ``NUMBA_CACHE_DIR`` directory where that is not
writable). A fresh clone would pay that inside its first benchmark, once per pool worker, so ``make setup`` runs
``gmmcd compile`` instead, as a package with C extensions builds them when it is installed. The kernels are reached
through the code that runs them: a leaderboard of every registered detector on a short benchmark (its rollouts
written and read back as the real ones are), then each fitted detector updated online, so that each kernel is
compiled for the argument types the real runs pass. An option that those runs leave out, the observer's
internal-torque model, is then run once on its own, and so is the supervised track's row, whose labelled runs the
short benchmark's few seconds cannot be sure to hold.
"""

from __future__ import annotations

import importlib
import pkgutil
import tempfile
import warnings
from dataclasses import replace
from pathlib import Path

from numba.core.registry import CPUDispatcher

COMPILED_PACKAGES = ("gmmcd_env", "detectors")
ONLINE_STEPS = 5
OUTCOMES = ("compiled", "loaded", "inside other kernels")  # what compile_kernels reports of each kernel


def kernels() -> dict[str, CPUDispatcher]:
    """Every numba dispatcher defined in ``COMPILED_PACKAGES``, by its qualified name."""
    found = {}
    for package_name in COMPILED_PACKAGES:
        package = importlib.import_module(package_name)
        for info in pkgutil.walk_packages(package.__path__, f"{package_name}."):
            module = importlib.import_module(info.name)
            for name, value in vars(module).items():
                if isinstance(value, CPUDispatcher) and value.__module__ == info.name:
                    found[f"{info.name}.{name}"] = value
    return found


def compile_kernels() -> dict[str, str]:
    """Run every kernel through its callers, compiling it or loading it from the cache; return what happened to each
    kernel, by name: "compiled" here (numba's cache missed it), "loaded", or run only "inside other kernels"."""
    from sklearn.exceptions import ConvergenceWarning

    from detectors import REGISTRY, load_detector
    from eval.bench.leaderboard import run_leaderboard
    from eval.bench.specs import BENCHMARKS, DEFAULT_BENCHMARK
    from gmmcd_env.data.infos import infos_of

    spec = replace(BENCHMARKS[DEFAULT_BENCHMARK], name="warm-up", arm_seeds=(0,), tier_arms=(),
                   fit_excitation_seeds=(0, 1), fit_seconds=0.5, test_episodes=1, test_seconds=3.0, headline="all")
    detectors = [load_detector(name) for name in REGISTRY]
    with tempfile.TemporaryDirectory() as cache, warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)  # mixtures of 500 samples: beside the point here
        result = run_leaderboard(spec, detectors, Path(cache), jobs=1, progress=False)
        infos = infos_of(result.arm_data(spec.arm_seeds[0])[1])[:ONLINE_STEPS]
    for evaluation in result.evaluations.values():
        evaluation.model.reset()
        for info in infos:
            evaluation.model.update(None, info)
    _run_observer_with_internal_torque()
    _run_supervised_detector()
    compiled, loaded, inside = OUTCOMES
    return {name: compiled if kernel.stats.cache_misses else loaded if kernel.stats.cache_hits else inside
            for name, kernel in kernels().items()}


def _run_observer_with_internal_torque() -> None:
    """One update of an observer that models part of the internal torque: the env's runs never pass that option."""
    import numpy as np

    from gmmcd_env.control.observer import MomentumObserver
    from gmmcd_env.core.constants import CONTROL_DT, N_JOINTS

    zeros = np.zeros(N_JOINTS)
    observer = MomentumObserver(N_JOINTS, CONTROL_DT, internal_torque=lambda q, qd: -0.1 * qd)
    observer.update(zeros, np.eye(N_JOINTS), np.zeros((N_JOINTS, N_JOINTS)), zeros, zeros, zeros)


def _run_supervised_detector() -> None:
    """The supervised row fitted on a few labelled seconds of noise with held contacts, then one online update."""
    import numpy as np
    import pandas as pd

    from detectors import BoostedClassifier
    from gmmcd_env.core.constants import CONTROL_DT, N_JOINTS

    rows = 2000
    contact = (np.arange(rows) // 250) % 2 == 1
    noise = np.random.default_rng(0).normal(size=(rows, N_JOINTS))
    frame = pd.DataFrame({"t": np.arange(rows) * CONTROL_DT, "in_collision": contact,
                          **{f"r{j + 1}": noise[:, j] + 5.0 * contact for j in range(N_JOINTS)},
                          **{f"tau_ext{j + 1}": 5.0 * contact for j in range(N_JOINTS)}})
    detector = BoostedClassifier(max_iter=2).fit(frame)
    detector.update(None, {"t": 0.0, "residual": np.zeros(N_JOINTS)})
