"""``gmmcd compile`` (run by ``make setup``) leaves every numba kernel in numba's on-disk cache, compiled for the
argument types the runs pass: a second process compiles nothing."""

import os
import subprocess
import sys

from eval.compiled_kernels import kernels

COMPILE = "from eval.cli.main import main; raise SystemExit(main(['compile']))"


def test_every_kernel_is_found():
    """One kernel from each package and layer that compiles: the simulator, the controller, the detectors."""
    assert {"gmmcd_env.sim.drive._integrate", "gmmcd_env.control.observer._update",
            "detectors.kernels.release_sample_score"} <= set(kernels())


def test_compile_fills_an_empty_cache_and_a_second_process_compiles_nothing(tmp_path):
    """Into an empty cache every kernel is compiled and indexed on disk; a fresh process running the same code then
    loads every kernel it calls (numba's cache misses none)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    first, second = (subprocess.run([sys.executable, "-c", COMPILE], capture_output=True, text=True, timeout=300,
                                    env=env) for _ in range(2))
    for result in (first, second):
        assert result.returncode == 0, result.stdout + result.stderr
    indexed = {path.name.split("-")[0] for path in tmp_path.rglob("*.nbi")}  # "<module>.<function>-<line>...nbi"
    expected = {".".join(name.split(".")[-2:]) for name in kernels()}
    assert expected <= indexed, f"not compiled: {sorted(expected - indexed)}"
    assert f"{len(kernels())} kernels: {len(kernels())} compiled" in first.stdout
    assert " 0 compiled" in second.stdout, second.stdout
