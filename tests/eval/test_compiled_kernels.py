"""``gmmcd compile`` (run by ``make setup``) leaves every numba kernel in numba's on-disk cache, compiled for the
argument types the runs pass: a second process compiles nothing."""

import subprocess
import sys
from pathlib import Path

from eval.compiled_kernels import kernels

COMPILE = "from eval.cli.main import main; raise SystemExit(main(['compile']))"


def test_every_kernel_is_found():
    """One kernel from each package and layer that compiles: the simulator, the controller, the detectors."""
    assert {"gmmcd_env.sim.drive._integrate", "gmmcd_env.control.observer._update",
            "detectors.kernels.release_sample_score"} <= set(kernels())


def test_compile_leaves_every_kernel_cached_and_a_second_process_compiles_nothing():
    """After ``gmmcd compile`` every kernel is indexed in numba's cache, the one the runs use (``make setup`` filled
    it; the first run here compiles only what an edit made stale): a fresh process running the same code then
    loads every kernel it calls (numba's cache misses none)."""
    first, second = (subprocess.run([sys.executable, "-c", COMPILE], capture_output=True, text=True, timeout=300)
                     for _ in range(2))
    for result in (first, second):
        assert result.returncode == 0, result.stdout + result.stderr
    found = kernels()
    directories = {Path(kernel._cache.cache_path) for kernel in found.values()}
    indexed = {path.name.split("-")[0] for directory in directories for path in directory.glob("*.nbi")}
    expected = {".".join(name.split(".")[-2:]) for name in found}  # "<module>.<function>-<line>...nbi"
    assert expected <= indexed, f"not compiled: {sorted(expected - indexed)}"
    assert f"{len(found)} kernels: " in first.stdout, first.stdout
    assert " 0 compiled" in second.stdout, second.stdout
