"""The library source files each stage of the workflow runs, found in their syntax trees.

Snakemake judges a ``script:`` by its own mtime and never sees the modules it imports, so
the workflow declares the library files each stage imports as its inputs: editing one
re-runs the stages that import it, and nothing else. The files are found by following the
imports in the sources' syntax trees (no module is imported to find them). The digest of an
estimator's files enters its estimates' settings (``roadest.study.settings.estimates_settings``),
so a job that runs every estimator of a cell recomputes only those whose code changed.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
"""The checkout's root (the workflow's working directory); library files are named relative
to it."""
SCRIPTS = ROOT / "scripts"
_NO_FOLLOW = {"roadest", "roadest.estimators._modules"}
"""Package aggregators: their files are listed, their imports not followed."""
STAGES = ("roads", "responses", "truth", "noisy", "estimates", "errors_table", "tables", "figures")
"""The workflow's stages; stage ``x`` runs the adapter ``scripts/make_x.py``."""


@functools.cache
def _module_path(mod: str) -> Path | None:
    rel = Path(*mod.split("."))
    for cand in (SCRIPTS / rel.with_suffix(".py"), SCRIPTS / rel / "__init__.py"):
        if cand.exists():
            return cand
    return None


@functools.cache
def _imports_of(mod: str, path: Path) -> frozenset[str]:
    """roadest modules imported by module ``mod`` (its file ``path``), from its syntax tree."""
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "roadest"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base.split(".")[0] != "roadest":
                continue
            found.add(base)
            for a in node.names:
                if _module_path(f"{base}.{a.name}") is not None:
                    found.add(f"{base}.{a.name}")
    return frozenset(found)


def library_closure(*modules: str) -> list[str]:
    """Source files of ``modules`` and of every roadest module they import, transitively,
    with their packages' ``__init__.py``, relative to :data:`ROOT`, sorted. A module outside
    roadest (an estimator from a plug-in) is listed by its absolute file and not followed."""
    seen, todo, files = set(), list(modules), set()
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        if mod.split(".")[0] != "roadest":
            spec = importlib.util.find_spec(mod)
            if spec is None or not spec.origin:
                raise ValueError(f"module {mod} has no source file to declare")
            files.add(Path(spec.origin).resolve())
            continue
        path = _module_path(mod)
        if path is None:
            raise ValueError(f"library module {mod} not found under {SCRIPTS}")
        files.add(path)
        parts = mod.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        if mod not in _NO_FOLLOW:
            todo += sorted(_imports_of(mod, path))
    return sorted(str(f.relative_to(ROOT)) if f.is_relative_to(ROOT) else str(f) for f in files)


@functools.cache
def code_digest(files: tuple[str, ...]) -> str:
    """Short SHA-256 of the contents of source ``files`` (relative to :data:`ROOT`, or
    absolute): an estimator's results carry the digest of the code that made them, so a
    job that runs every estimator of a cell recomputes only those whose code changed."""
    h = hashlib.sha256()
    for f in files:
        path = Path(f) if Path(f).is_absolute() else ROOT / f
        h.update(f.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()[:16]


@functools.cache
def stage_sources(stage: str, estimator: str | None = None) -> tuple[str, ...]:
    """The source files a stage runs: its adapter's helper module and the roadest modules
    that the adapter (``scripts/make_<stage>.py``) and the helper import, with what those
    import in turn (found in their syntax trees, not written down twice); for
    ``"estimates"``, also the estimator's own module and what it imports."""
    if stage not in STAGES:
        raise ValueError(f"stage must be one of {', '.join(STAGES)}, got {stage!r}")
    mods = set(_imports_of(f"make_{stage}", SCRIPTS / f"make_{stage}.py"))
    if stage == "estimates":
        from roadest import estimators

        if estimator is None:
            raise ValueError("the estimates stage's sources depend on the estimator: name it")
        mods.add(estimators.get(estimator).module)
    return tuple(library_closure(*sorted(mods)))


def estimator_code(estimator: str) -> str:
    """The code digest of an estimator's estimates: :func:`code_digest` of the files its
    stage runs (:func:`stage_sources`)."""
    return code_digest(stage_sources("estimates", estimator))
