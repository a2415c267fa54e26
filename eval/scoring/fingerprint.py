"""What a score depends on: the code of the detector and of the scoring, hashed for cache keys.

An allowlist, as the simulator's fingerprint (``gmmcd_env.utils.fingerprint``): ``eval/scoring`` (what an
evaluation holds), the loading of the cached rollouts and ``gmmcd_env/core`` (signal names, the friction curve, the
duration weights), hashed whole; of the ``detectors`` package only the modules a detector's code imports, directly
or through each other, from the source files of its classes and of the detectors among its parameters (a plug-in
detector lives elsewhere). So an edit to one detector's module re-evaluates the detectors that import it, not the
whole leaderboard. Files are hashed with their paths. The command line, the reports and the statistics over arms
are not on it: they change no score.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import inspect
from collections.abc import Iterable
from pathlib import Path

import detectors
from gmmcd_env.utils.fingerprint import source_files

ROOT = Path(detectors.__file__).resolve().parent.parent  # where the three packages sit side by side
# eval/bench/rollouts.py: load() renumbers the episodes that the duration weights and GMM-cv's folds follow.
SCORING = ("detectors", "eval/scoring", "eval/bench/rollouts.py", "gmmcd_env/core")
FOLLOWED = "detectors"  # the entry of SCORING hashed module by module, as the detector's code imports it


def _module_files(name: str) -> list[Path]:
    """The file of the module or package ``name`` under ``ROOT``, if it is there."""
    module = ROOT.joinpath(*name.split("."))
    return [f for f in (module.with_suffix(".py"), module / "__init__.py") if f.is_file()]


def _source_file(cls: type) -> Path | None:
    """The file that defines ``cls``: under ``ROOT`` for the project's own packages, else wherever it lies."""
    if cls.__module__.split(".")[0] == FOLLOWED:
        return next(iter(_module_files(cls.__module__)), None)
    try:
        return Path(inspect.getsourcefile(cls)).resolve()
    except TypeError:  # a built-in class
        return None


@functools.cache
def _imported_names(path: Path) -> frozenset[str]:
    """The dotted names every import statement of the source at ``path`` names (those inside functions too), and
    for ``from a import b`` also ``a.b``, which may be a module; relative imports resolved inside ``ROOT``. Parsed
    once per file and process (every digest of a run parses the same files): a process that changes a file's imports
    must clear it, as the tests do."""
    names = set()
    for node in ast.walk(ast.parse(path.read_bytes(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:  # relative: against the file's own package
                if not path.is_relative_to(ROOT):
                    continue
                package = path.relative_to(ROOT).parent.parts
                module = ".".join((*package[: len(package) - node.level + 1], *([module] if module else [])))
            names |= {module, *(f"{module}.{alias.name}" for alias in node.names)}
    return frozenset(names)


def imported_files(starts: Iterable[Path]) -> set[Path]:
    """The files of the ``FOLLOWED`` package's modules that the sources ``starts`` import, directly or through each
    other, with those of ``starts`` that lie in it."""
    package = ROOT / FOLLOWED
    todo, seen = list(starts), set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for name in _imported_names(path):
            if name.split(".")[0] == FOLLOWED:
                todo += _module_files(name)
    return {p for p in seen if p.is_relative_to(package)}


def detector_classes(detector: object) -> tuple[type, ...]:
    """The class of ``detector`` and of every detector among its (deep) parameters, whose code a score runs."""
    params = detector.get_params(deep=True) if callable(getattr(detector, "get_params", None)) else {}
    parts = {type(v) for v in params.values() if callable(getattr(v, "get_params", None))}
    return (type(detector), *sorted(parts - {type(detector)}, key=lambda c: (c.__module__, c.__qualname__)))


@functools.cache
def scoring_digest(*classes: type) -> bytes:
    """SHA-256 of the files a score of detectors of ``classes`` depends on (the module docstring), read once per
    set of classes and process."""
    own = {f for cls in classes for base in cls.__mro__ if (f := _source_file(base)) is not None}
    whole = set(source_files(ROOT, tuple(e for e in SCORING if e != FOLLOWED)))
    files = whole | imported_files(own) | {f for f in own if not f.is_relative_to(ROOT / FOLLOWED)}
    digest = hashlib.sha256()
    for path in sorted(files):
        name = path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)
        digest.update(name.encode())
        digest.update(path.read_bytes())
    return digest.digest()
