"""``gmmcd compile`` (run by ``make setup``) leaves every numba kernel in numba's on-disk cache."""

import os
import subprocess
import sys

from eval.compiled_kernels import kernels


def test_every_kernel_is_found():
    names = kernels()
    # one from each package and layer that compiles: the simulator, the controller, the detectors
    assert {"gmmcd_env.sim.drive._integrate", "gmmcd_env.control.observer._update",
            "detectors.kernels.release_sample_score"} <= set(names)


def test_compile_fills_an_empty_cache_with_every_kernel(tmp_path):
    code = "from eval.cli.main import main; raise SystemExit(main(['compile']))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                            env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    assert result.returncode == 0, result.stdout + result.stderr
    indexed = {path.name.split("-")[0] for path in tmp_path.rglob("*.nbi")}  # "<module>.<function>-<line>...nbi"
    expected = {".".join(name.split(".")[-2:]) for name in kernels()}
    assert expected <= indexed, f"not compiled: {sorted(expected - indexed)}"
    assert f"{len(kernels())} kernels" in result.stdout
