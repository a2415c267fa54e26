"""``gmmcd compile`` (run by ``make setup``) leaves every numba kernel in numba's on-disk cache, compiled for the
argument types the runs pass: a second process compiles nothing."""

import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

from eval.compiled_kernels import kernels

# `gmmcd compile`, printing after its summary what happened to each kernel.
COMPILE = """import json
import eval.compiled_kernels as module
from eval.cli.main import main
outcomes, compile_kernels = {}, module.compile_kernels
module.compile_kernels = lambda: outcomes.update(compile_kernels()) or outcomes
code = main(["compile"])
print(json.dumps(outcomes))
raise SystemExit(code)"""
OUTCOMES = "import json; from eval.compiled_kernels import compile_kernels; print(json.dumps(compile_kernels()))"


def test_every_kernel_is_found():
    """One kernel from each package and layer that compiles: the simulator, the controller, the detectors."""
    assert {"gmmcd_env.sim.drive._integrate", "gmmcd_env.control.observer._update",
            "detectors.kernels.release_sample_score"} <= set(kernels())


def called_inside_other_kernels(found: dict) -> set[str]:
    """The kernels whose name is called in another kernel's source."""
    return {name for name in found for other, kernel in found.items() if other != name
            and re.search(rf"\b{name.split('.')[-1]}\(", inspect.getsource(kernel.py_func))}


def test_compile_leaves_every_kernel_cached_and_a_second_process_compiles_nothing():
    """After ``gmmcd compile`` every kernel is indexed in numba's cache, the one the runs use (``make setup`` filled
    it): a fresh process running the same code then loads every kernel it calls (numba's cache misses none), and
    every kernel it does not load runs inside another one (a kernel the compile step never reaches would otherwise
    sit in the cache from earlier runs unnoticed). The compile run here is that fresh process, unless an edit made a
    kernel stale: then it compiles it, and a second process must compile nothing."""
    first = subprocess.run([sys.executable, "-c", COMPILE], capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stdout + first.stderr
    outcomes = json.loads(first.stdout.splitlines()[-1])
    if "compiled" in outcomes.values():
        second = subprocess.run([sys.executable, "-c", OUTCOMES], capture_output=True, text=True, timeout=300)
        assert second.returncode == 0, second.stdout + second.stderr
        outcomes = json.loads(second.stdout.splitlines()[-1])
    found = kernels()
    assert sorted(outcomes) == sorted(found)
    assert [name for name, what in outcomes.items() if what == "compiled"] == [], outcomes
    nested = {name for name, what in outcomes.items() if what == "inside other kernels"}
    called = called_inside_other_kernels(found)
    assert nested <= called, f"never reached: {sorted(nested - called)}"
    directories = {Path(kernel._cache.cache_path) for kernel in found.values()}
    indexed = {path.name.split("-")[0] for directory in directories for path in directory.glob("*.nbi")}
    expected = {".".join(name.split(".")[-2:]) for name in found}  # "<module>.<function>-<line>...nbi"
    assert expected <= indexed, f"not compiled: {sorted(expected - indexed)}"
    assert f"{len(found)} kernels: " in first.stdout, first.stdout
