"""Compile every numba kernel into numba's on-disk cache ahead of the first real run.

The simulator's and the detectors' kernels are compiled with ``cache=True``: the first process that calls one
compiles it (about 8 s for all of them on one core here) and every later process loads it from ``__pycache__``. A fresh
clone would pay that inside its first benchmark, once per pool worker, so ``make setup`` runs ``gmmcd compile``
instead, as a package with C extensions builds them when it is installed. The kernels are reached through the code
that uses them (a short rollout, then every registered detector evaluated offline and updated online), so that each
is compiled for the argument types the real runs pass.
"""

from __future__ import annotations

import importlib
import pkgutil
import warnings
from pathlib import Path

COMPILED_PACKAGES = ("gmmcd_env", "detectors")
ONLINE_STEPS = 5


def kernels() -> dict[str, object]:
    """Every numba dispatcher defined in ``COMPILED_PACKAGES``, by its qualified name."""
    from numba.core.registry import CPUDispatcher

    found = {}
    for package_name in COMPILED_PACKAGES:
        package = importlib.import_module(package_name)
        for info in pkgutil.walk_packages(package.__path__, f"{package_name}."):
            module = importlib.import_module(info.name)
            for name, value in vars(module).items():
                if isinstance(value, CPUDispatcher) and value.__module__ == info.name:
                    found[f"{info.name}.{name}"] = value
    return found


def uncached_kernels() -> list[str]:
    """The kernels of ``kernels()`` that numba's on-disk cache holds no index for (never compiled here yet)."""
    # numba has no public way to ask whether a function is cached; its FunctionCache knows the index file's path
    return [name for name, kernel in kernels().items() if not Path(kernel._cache._cache_file._index_path).exists()]


def compile_kernels() -> list[str]:
    """Run each kernel once through its callers, compiling or loading it; return ``uncached_kernels()`` after that
    (empty: every kernel is in the cache)."""
    import gmmcd_env
    from detectors import REGISTRY
    from eval.scoring.evaluation import evaluate
    from gmmcd_env.core.constants import N_JOINTS
    from gmmcd_env.core.signals import DETECTOR_SIGNALS

    fit = gmmcd_env.collect(episodes=2, seed=0, trajectory="excitation", pushes=False, episode_seconds=1.0)
    test = gmmcd_env.collect(episodes=1, seed=3, episode_seconds=3.0)  # the first push comes after 1 s
    columns = {key: [f"{prefix}{i}" for i in range(1, N_JOINTS + 1)] for prefix, key in DETECTOR_SIGNALS.items()}
    infos = [{"t": float(test["t"].iloc[k]), **{key: test[c].iloc[k].to_numpy(float) for key, c in columns.items()}}
             for k in range(ONLINE_STEPS)]  # as the env hands them over
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tiny fits: unconverged mixtures and such are beside the point here
        for name, cls in REGISTRY.items():
            model = evaluate(name, cls(), fit, test).model
            model.reset()
            for info in infos:
                model.update(None, info)
    return uncached_kernels()
