"""The cache keys' source fingerprints: which edits change them, and that their allowlists cover every module
a monitor-task rollout or a score imports."""

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import eval.scoring.fingerprint
import gmmcd_env
from detectors import (
    FastRelease,
    FreeDecayLowPassedGMM,
    FreeDecayRelease,
    GMMDetector,
    GMRDetector,
    LowPassedGMM,
    TotalResidual,
)
from eval.scoring.evaluation import evaluate
from eval.scoring.fingerprint import ROOT, SCORING, _imported_names, detector_classes, imported_files, scoring_digest
from gmmcd_env.utils.fingerprint import PACKAGE, SIMULATION, simulator_fingerprint, source_digest, source_files

PACKAGES = ("gmmcd_env", "detectors", "eval")


@pytest.fixture
def copy(tmp_path):
    """The three packages' trees copied side by side (without __pycache__), as ROOT holds them."""
    for name in PACKAGES:
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


@pytest.fixture(autouse=True)
def fresh_scoring_digest():
    """``scoring_digest`` is cached per class, the files' imports per path: no test sees another's (or a copy's)."""
    scoring_digest.cache_clear()
    _imported_names.cache_clear()
    yield
    scoring_digest.cache_clear()
    _imported_names.cache_clear()


def edit(path: Path) -> None:
    path.write_text(path.read_text() + "\nEDITED = True\n") if path.exists() else path.write_text("NEW = 1\n")


def test_source_digest_is_the_hash_of_relative_paths_and_bytes_of_the_source_files(tmp_path):
    """Per the definition: SHA-256 over each .py/.urdf file's path relative to the root, then its bytes, in path
    order; directories recursively, other files (text, bytecode) left out."""
    files = {"a.py": b"A = 1\n", "pkg/b.py": b"B = 2\n", "pkg/deep/c.urdf": b"<robot/>", "pkg/notes.txt": b"no",
             "pkg/__pycache__/b.cpython-311.pyc": b"\0bytecode"}
    for name, data in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    expected = hashlib.sha256(b"a.py" + b"A = 1\n" + b"pkg/b.py" + b"B = 2\n" + b"pkg/deep/c.urdf" + b"<robot/>")
    assert source_digest(tmp_path, ("a.py", "pkg")) == expected.hexdigest()
    assert source_files(tmp_path, ("pkg", "a.py")) == [tmp_path / "a.py", tmp_path / "pkg/b.py",
                                                        tmp_path / "pkg/deep/c.urdf"]


def test_a_copy_of_the_tree_has_the_same_digest(copy):
    """The digest hashes paths relative to the package, so a checkout elsewhere keeps its caches."""
    assert source_digest(copy / "gmmcd_env", SIMULATION) == source_digest(PACKAGE, SIMULATION)


@pytest.mark.parametrize("module", ["sim/friction.py", "tasks/pushes.py", "sim/new_effect.py", "sim/extra/__init__.py",
                                    "core/constants.py", "control/observer.py", "envs/monitor.py", "data/dataset.py",
                                    "__init__.py", "assets/lowcost_arm.urdf"])
def test_editing_or_adding_simulator_source_changes_the_digest(copy, module):
    """An edit to (or a new module in) what shapes a rollout changes the simulator's digest."""
    root = copy / "gmmcd_env"
    before = source_digest(root, SIMULATION)
    (root / module).parent.mkdir(exist_ok=True)
    edit(root / module)
    assert source_digest(root, SIMULATION) != before


@pytest.mark.parametrize("module", ["eval/cli/demo.py", "gmmcd_env/policies/reaction.py", "gmmcd_env/envs/react.py",
                                    "gmmcd_env/envs/trigger.py", "gmmcd_env/tasks/contacts.py", "gmmcd_env/sim/notes.txt",
                                    "gmmcd_env/sim/__pycache__/friction.cpython-311.pyc"])
def test_editing_what_shapes_no_rollout_keeps_the_digest(copy, module):
    """The command line, the react task, its policies and non-source files change no cached rollout."""
    before = source_digest(copy / "gmmcd_env", SIMULATION)
    (copy / module).parent.mkdir(exist_ok=True)
    edit(copy / module)
    assert source_digest(copy / "gmmcd_env", SIMULATION) == before


def scoring_of(monkeypatch, root: Path, *classes: type) -> bytes:
    """``scoring_digest(*classes)`` (default the GMM's) with the three packages read from ``root``."""
    monkeypatch.setattr(eval.scoring.fingerprint, "ROOT", root)
    scoring_digest.cache_clear()
    return scoring_digest(*(classes or (GMMDetector,)))


@pytest.mark.parametrize(("module", "cls"), [
    ("detectors/gmm.py", GMMDetector), ("detectors/base.py", GMMDetector), ("detectors/mixture_cache.py", GMMDetector),
    ("detectors/residual.py", TotalResidual), ("detectors/release.py", FreeDecayRelease),
    ("detectors/kernels.py", LowPassedGMM), ("detectors/residual.py", LowPassedGMM), ("eval/scoring/metrics.py", GMMDetector),
    ("eval/scoring/events.py", TotalResidual), ("gmmcd_env/core/durations.py", GMMDetector),
    ("eval/scoring/new.py", GMMDetector)])
def test_editing_scoring_source_changes_the_scoring_digest(copy, monkeypatch, module, cls):
    """An edit to a module the detector's code imports (directly or through another, as LowPassedGMM the kernels
    and the residuals), the scoring or gmmcd_env.core (or a new scoring module) changes the digest."""
    before = scoring_of(monkeypatch, copy, cls)
    edit(copy / module)
    assert scoring_of(monkeypatch, copy, cls) != before


@pytest.mark.parametrize(("module", "cls"), [
    ("detectors/free_decay.py", GMMDetector), ("detectors/free_decay.py", FastRelease),
    ("detectors/release.py", LowPassedGMM), ("detectors/evidence.py", GMRDetector), ("detectors/gmm.py", TotalResidual),
    ("detectors/new.py", GMMDetector), ("detectors/__init__.py", TotalResidual)])
def test_editing_a_detector_module_another_does_not_import_keeps_its_digest(copy, monkeypatch, module, cls):
    """A detector researcher's edit to one detector re-evaluates the detectors that import its module, not the
    others: the digest holds only the detectors modules the class's code imports (the package's registry not)."""
    before = scoring_of(monkeypatch, copy, cls)
    edit(copy / module)
    assert scoring_of(monkeypatch, copy, cls) == before


def test_a_detector_among_the_parameters_brings_its_module(copy, monkeypatch):
    """GMM-lp-release with GMM-lp-decay's fast part runs free_decay's code, which release.py does not import: the
    key's classes are the detector's and its parameters' detectors, and an edit there changes the digest."""
    classes = detector_classes(FastRelease(fast=FreeDecayLowPassedGMM()))
    assert classes == (FastRelease, FreeDecayLowPassedGMM)
    before = scoring_of(monkeypatch, copy, *classes)
    edit(copy / "detectors/free_decay.py")
    assert scoring_of(monkeypatch, copy, *classes) != before


@pytest.mark.parametrize("module", ["eval/cli/leaderboard.py", "eval/report/outputs.py", "eval/stats.py",
                                    "gmmcd_env/sim/friction.py", "gmmcd_env/envs/monitor.py"])
def test_editing_what_shapes_no_score_keeps_the_scoring_digest(copy, monkeypatch, module):
    """The command line, reports, statistics over arms and the simulator (keyed by the rollouts) change no
    score's digest."""
    before = scoring_of(monkeypatch, copy)
    edit(copy / module)
    assert scoring_of(monkeypatch, copy) == before


def test_a_listed_path_that_does_not_exist_raises(copy):
    """A renamed or deleted module on the list raises, naming it, rather than dropping out of the key."""
    (copy / "gmmcd_env/tasks/pushes.py").rename(copy / "gmmcd_env/tasks/pushing.py")
    with pytest.raises(FileNotFoundError, match="pushes.py"):
        source_digest(copy / "gmmcd_env", SIMULATION)
    with pytest.raises(FileNotFoundError, match="no_such_package"):
        source_files(copy, ("detectors", "no_such_package"))


ROLLOUT = ("import sys, gmmcd_env\n"
           "gmmcd_env.collect(episodes=1, seed=0, episode_seconds=0.1)\n"
           "for name, module in sorted(sys.modules.items()):\n"
           "    if (name == 'gmmcd_env' or name.startswith('gmmcd_env.')) and getattr(module, '__file__', None):\n"
           "        print(module.__file__)\n")


@pytest.fixture(scope="module")
def uncovered():
    """``uncovered(allowlist)``: the files of the gmmcd_env modules a short monitor-task rollout imports (in a fresh
    process, run once) that ``allowlist`` misses."""
    result = subprocess.run([sys.executable, "-c", ROLLOUT], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    imported = [Path(line).resolve() for line in result.stdout.splitlines()]
    assert PACKAGE / "envs/monitor.py" in imported and PACKAGE / "sim/friction.py" in imported

    def files_missing(allowlist) -> list[Path]:
        covered = set(source_files(PACKAGE, allowlist))
        return [f for f in imported if f not in covered]

    return files_missing


def test_simulation_covers_every_module_a_rollout_imports(uncovered):
    assert uncovered(SIMULATION) == []


@pytest.mark.parametrize("entry", ["sim", "core", "control", "__init__.py", "envs/monitor.py", "envs/factory.py",
                                   "tasks/pushes.py", "tasks/trajectories.py", "data/dataset.py"])
def test_dropping_an_entry_leaves_an_imported_module_uncovered(uncovered, entry):
    """The completeness check sees a missing entry (so it would see a module the list forgot)."""
    missing = uncovered(tuple(e for e in SIMULATION if e != entry))
    assert missing and all(f.is_relative_to(PACKAGE / entry) for f in missing)


def test_simulation_covers_the_arm_model():
    """The URDF the simulator loads is hashed with the source."""
    assert Path(gmmcd_env.URDF_PATH).resolve() in source_files(PACKAGE, SIMULATION)


def scoring_modules_missing(allowlist) -> list[Path]:
    """The files of the loaded modules of detectors, eval.scoring, eval.bench.rollouts (whose ``load`` builds the
    frames a benchmark scores) and gmmcd_env.core that ``allowlist`` misses."""
    prefixes = ("detectors", "eval.scoring", "eval.bench.rollouts", "gmmcd_env.core")
    loaded = {Path(m.__file__).resolve() for name, m in list(sys.modules.items())
              if any(name == p or name.startswith(p + ".") for p in prefixes) and getattr(m, "__file__", None)}
    assert ROOT / "eval/scoring/evaluation.py" in loaded and ROOT / "gmmcd_env/core/durations.py" in loaded
    return sorted(loaded - set(source_files(ROOT, allowlist)))


@pytest.fixture(scope="module")
def evaluated(excitation_8s, pushed_8s):
    """An evaluation of TR and of GMM (few components) on the small shared runs, as a benchmark arm's (whose
    frames eval.bench.rollouts.load builds): what a score imports is loaded."""
    import eval.bench.rollouts  # noqa: F401  (the loading of a benchmark's frames)

    evaluate("TR", TotalResidual(), excitation_8s, pushed_8s)
    evaluate("GMM", GMMDetector(max_components=2), excitation_8s, pushed_8s)


SMALL_DECAY = FreeDecayRelease(LowPassedGMM(GMMDetector(max_components=2)),
                               FreeDecayLowPassedGMM(GMMDetector(max_components=2)))


@pytest.mark.parametrize("detector", [TotalResidual(), GMMDetector(max_components=2), SMALL_DECAY],
                         ids=["TR", "GMM", "GMM-lp-decay"])
def test_the_digest_holds_every_detectors_module_whose_code_an_evaluation_runs(excitation_8s, pushed_8s, detector):
    """Every detectors module with a Python function called while the detector is evaluated (a profile hook sees
    each call) is among the files its digest hashes; GMM-lp-decay runs five modules' code, so the check has teeth."""
    package = ROOT / "detectors"
    ran = set()

    def hook(frame, event, arg):
        if event == "call" and (path := Path(frame.f_code.co_filename)).is_relative_to(package):
            ran.add(path)

    sys.setprofile(hook)
    try:
        evaluate("probe", detector, excitation_8s, pushed_8s)
    finally:
        sys.setprofile(None)
    own = {Path(sys.modules[c.__module__].__file__).resolve() for c in detector_classes(detector)}
    assert ran and ran <= imported_files(own)
    if detector is SMALL_DECAY:
        assert {package / f for f in ("free_decay.py", "release.py", "smoothed.py", "gmm.py", "base.py")} <= ran


def test_scoring_covers_every_module_an_evaluation_imports(evaluated):
    assert scoring_modules_missing(SCORING) == []


@pytest.mark.parametrize("entry", SCORING)
def test_dropping_a_scoring_entry_leaves_an_imported_module_uncovered(evaluated, entry):
    missing = scoring_modules_missing(tuple(e for e in SCORING if e != entry))
    assert missing and all(f.is_relative_to(ROOT / entry) for f in missing)


def test_simulator_fingerprint_is_the_short_digest_of_the_simulation_allowlist():
    assert PACKAGE == Path(gmmcd_env.__file__).resolve().parent
    assert simulator_fingerprint() == source_digest(PACKAGE, SIMULATION)[:16]
