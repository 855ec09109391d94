"""The library source files each stage of the workflow runs, found in their syntax trees.

Snakemake judges a ``script:`` by its own file and never sees the modules it imports, so the
workflow declares the library files each stage runs as its inputs: editing one re-runs the
stages that run it, and nothing else. The files are found by following the imports in the
syntax trees of a checkout's files (``root``: the workflow's base directory, whose
``scripts/`` holds the adapters and the library; nothing is imported to find them). The
digest of an estimator's files enters its estimates' settings, so a job that runs every
estimator of a cell recomputes only those whose code changed, and the digest of the scoring
code enters the errors' settings, so a scoring edit re-scores without estimating again.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import json
from pathlib import Path

NO_FOLLOW = frozenset({"roadest", "roadest.estimators._modules"})
"""Package aggregators: their files are listed, their imports not followed."""
STAGES = (
    "roads",
    "responses",
    "truth",
    "noisy",
    "estimates",
    "errors_table",
    "tables",
    "figures",
    "results",
)
"""The workflow's stages; stage ``x`` runs the adapter ``scripts/make_x.py``."""
PARTS = {"estimating": "roadest.study.estimation", "scoring": "roadest.study.scoring"}
"""The two parts of the estimates stage, each its own digest: an estimator's estimates carry
the estimating part's (with the estimator's own modules), its errors the scoring part's."""


@functools.cache
def module_path(root: str, mod: str) -> Path | None:
    """The file of module ``mod`` under ``root/scripts``, or None."""
    rel = Path(*mod.split("."))
    scripts = Path(root) / "scripts"
    for cand in (scripts / rel.with_suffix(".py"), scripts / rel / "__init__.py"):
        if cand.exists():
            return cand
    return None


def _statements(body):
    """Every statement of a body, nested ones included (imports are statements: the
    expressions, most of a tree's nodes, need no visit)."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            inner = getattr(node, field, None)
            if isinstance(inner, list):
                yield from _statements(inner)


_PARSED: dict[str, list] = {}
"""SHA-256 of a file's bytes -> its import statements (:func:`import_statements`), filled
as files are parsed and by :func:`load_parsed`."""
_USED: set[str] = set()  # the keys of _PARSED this process asked for


def import_statements(source: bytes, filename: str = "<source>") -> list:
    """The import statements of a Python source, from its syntax tree, deferred ones included:
    ``[level, module, names]`` per statement, ``level`` -1 for ``import a, b`` (``names``
    the imported modules, ``module`` empty), else the relative level of ``from module import
    names`` (0 for an absolute import). The result depends on the bytes alone, so it is kept
    per digest of them: a file is parsed again only when its content changes."""
    key = hashlib.sha256(source).hexdigest()
    _USED.add(key)
    found = _PARSED.get(key)
    if found is None:
        found = []
        for node in _statements(ast.parse(source, filename).body):
            if isinstance(node, ast.Import):
                found.append([-1, "", [a.name for a in node.names]])
            elif isinstance(node, ast.ImportFrom):
                found.append([node.level, node.module or "", [a.name for a in node.names]])
        _PARSED[key] = found
    return found


def load_parsed(path: str | Path) -> int:
    """Add the import statements saved by :func:`save_parsed` in ``path`` to what
    :func:`import_statements` knows; a missing or unreadable file adds nothing. Returns the
    number of files' statements loaded."""
    try:
        saved = json.loads(Path(path).read_text())
        entries = {k: v for k, v in saved.items() if isinstance(k, str) and isinstance(v, list)}
    except (OSError, ValueError, AttributeError):
        return 0
    _PARSED.update(entries)
    return len(entries)


def save_parsed(path: str | Path) -> None:
    """Save the import statements of the files this process asked for
    (:func:`import_statements`) to ``path``, for :func:`load_parsed` in the next process
    (the workflow keeps them in ``.snakemake/``: a no-op run parses no file again). Written
    under a temporary name and renamed; nothing is written when the file holds them already."""
    keep = {k: _PARSED[k] for k in sorted(_USED) if k in _PARSED}
    path = Path(path)
    try:
        if json.loads(path.read_text()) == keep:
            return
    except (OSError, ValueError):
        pass
    from .. import artifact_files  # deferred: pyarrow's import, only when there is news

    path.parent.mkdir(parents=True, exist_ok=True)
    with artifact_files.atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(keep))


@functools.cache
def imports_of(root: str, mod: str, path: Path) -> frozenset[str]:
    """roadest modules imported by module ``mod`` (its file ``path``), from its syntax tree,
    deferred imports included."""
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    found = set()
    for level, module, names in import_statements(path.read_bytes(), str(path)):
        if level < 0:
            found |= {n for n in names if n.split(".")[0] == "roadest"}
            continue
        if level:
            base = package.split(".")
            base = base[: len(base) - level + 1]
            base = ".".join(base + ([module] if module else []))
        else:
            base = module
        if base.split(".")[0] != "roadest":
            continue
        found.add(base)
        for name in names:
            if module_path(root, f"{base}.{name}") is not None:
                found.add(f"{base}.{name}")
    return frozenset(found)


def closure(root: str, *modules: str) -> tuple[str, ...]:
    """Source files of ``modules`` and of every roadest module they import, transitively,
    with their packages' ``__init__.py``, relative to ``root``, sorted. A module outside
    roadest (an estimator from a plug-in) is listed by its absolute file and not followed."""
    base = Path(root)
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
        path = module_path(root, mod)
        if path is None:
            raise ValueError(f"library module {mod} not found under {base / 'scripts'}")
        files.add(path)
        parts = mod.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        if mod not in NO_FOLLOW:
            todo += sorted(imports_of(root, mod, path))
    rel = (str(f.relative_to(base)) if f.is_relative_to(base) else str(f) for f in files)
    return tuple(sorted(rel))


@functools.cache
def stage_sources(root: str, stage: str, modules: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The source files a stage runs: the adapter ``scripts/make_<stage>.py``, the roadest
    modules it imports and ``modules`` (what a job of the stage runs beyond them: an
    estimator's module, a condition's vehicle model), with what those import in turn;
    relative to ``root`` (the checkout)."""
    if stage not in STAGES:
        raise ValueError(f"stage must be one of {', '.join(STAGES)}, got {stage!r}")
    adapter = Path(root) / "scripts" / f"make_{stage}.py"
    mods = set(imports_of(root, f"make_{stage}", adapter)) | set(modules)
    files = {*closure(root, *sorted(mods)), str(adapter.relative_to(root))}
    return tuple(sorted(files))


@functools.cache
def code_digest(root: str, files: tuple[str, ...]) -> str:
    """Short SHA-256 of the contents of source ``files`` (relative to ``root``, or
    absolute)."""
    h = hashlib.sha256()
    for f in files:
        path = Path(f) if Path(f).is_absolute() else Path(root) / f
        h.update(f.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()[:16]


@functools.cache
def part_sources(root: str, part: str, modules: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The source files one part of the estimates stage runs (:data:`PARTS`): the stage's
    adapter, the part's module and ``modules`` (an estimator's), with what they import."""
    if part not in PARTS:
        raise ValueError(f"part must be one of {', '.join(PARTS)}, got {part!r}")
    files = {*closure(root, PARTS[part], *modules), "scripts/make_estimates.py"}
    return tuple(sorted(files))


def part_code(root: str, part: str, modules: tuple[str, ...] = ()) -> str:
    """The digest of the files a part of the estimates stage runs (:func:`part_sources`)."""
    return code_digest(root, part_sources(root, part, tuple(modules)))
