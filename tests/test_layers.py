"""The library's layers hold: a lower layer never imports a higher one (read from the
modules' syntax trees; nothing is imported), every module is placed in a layer, and one
atomic writer serves the whole library (docs/design.md, "Layers")."""

import ast
from pathlib import Path

import pytest

LIB = Path(__file__).resolve().parents[1] / "scripts" / "roadest"

LAYERS = {
    "core": 0,
    "estimators": 1,
    "user": 2,
    "study": 2,
    "report": 3,
    "cli": 4,
}
"""Low to high. The user side (a user's own drives) and the study are peers: neither
imports the other."""

PLACED = {
    "roadest": "core",
    "roadest.units": "core",
    "roadest._checks": "core",
    "roadest.iso8608": "core",
    "roadest.iri": "core",
    "roadest.vehicle": "core",
    "roadest.halfcar": "core",
    "roadest.noise": "core",
    "roadest.logger_model": "core",
    "roadest.profile_files": "core",
    "roadest.features": "core",
    "roadest.metrics": "core",
    "roadest.truth": "core",
    "roadest.artifact_files": "core",
    "roadest.scheduling": "core",
    "roadest.spectral": "core",
    "roadest.geo": "core",
    "roadest.conditioning": "core",
    "roadest.confinement": "core",
    "roadest.calibration": "estimators",
    "roadest.estimators": "estimators",
    "roadest.logger_files": "user",
    "roadest.segments": "user",
    "roadest.stretches": "user",
    "roadest.sections": "user",
    "roadest.reference_iri": "user",
    "roadest.recording": "user",
    "roadest.drive": "user",
    "roadest.survey": "user",
    "roadest.study": "study",
    "roadest.config": "study",
    "roadest.report": "report",
    "roadest.paper": "report",
    "roadest.cli": "cli",
}
"""Module or package -> layer; a package's modules share its layer unless placed on their
own. ``config`` checks the study's config file, so it sits with the study; ``paper`` re-exports ``report.paper``."""


def modules() -> dict[str, Path]:
    """Every module of the library: dotted name -> file."""
    out = {}
    for path in sorted(LIB.rglob("*.py")):
        parts = path.relative_to(LIB.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def layer_of(mod: str) -> str | None:
    """The layer of a module: its own placement, else its nearest placed package's."""
    parts = mod.split(".")
    for i in range(len(parts), 0, -1):
        name = ".".join(parts[:i])
        if name in PLACED and (i == len(parts) or name != "roadest"):
            return PLACED[name]
    return None


def imports(mod: str, path: Path, known) -> set[str]:
    """roadest modules a module imports anywhere in its file (deferred imports included)."""
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "roadest"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base.split(".")[0] != "roadest":
                continue
            subs = {f"{base}.{a.name}" for a in node.names} & set(known)
            found |= subs or {base}
    return found


MODULES = modules()
LEAKS: dict[str, str] = {}
"""Known leaks, each expected to fail (strictly: a mended one fails until it is struck off)."""
WRITERS: dict[str, str] = {}
"""Known atomic writers beside roadest.artifact_files, as :data:`LEAKS`."""


def test_every_module_is_placed_in_a_layer():
    unplaced = sorted(m for m in MODULES if layer_of(m) is None)
    assert not unplaced, f"place these modules in a layer (tests/test_layers.py PLACED): {unplaced}"


def test_the_import_reader_sees_deferred_and_relative_imports(tmp_path):
    """The reader itself, on a module of known imports."""
    path = tmp_path / "x.py"
    path.write_text("from . import seeds\ndef f():\n    from ..cli import main\n")
    got = imports("roadest.study.x", path, {"roadest.study.seeds", "roadest.cli"})
    assert got == {"roadest.study.seeds", "roadest.cli"}


@pytest.mark.parametrize(
    "mod",
    [
        pytest.param(m, marks=pytest.mark.xfail(reason=LEAKS[m], strict=True)) if m in LEAKS else m
        for m in sorted(MODULES)
    ],
)
def test_no_module_imports_a_higher_layer(mod):
    own = layer_of(mod)
    bad = []
    for target in sorted(imports(mod, MODULES[mod], MODULES)):
        theirs = layer_of(target)
        if theirs is None:
            continue  # unplaced: the test above names it
        higher = LAYERS[theirs] > LAYERS[own]
        peer = LAYERS[theirs] == LAYERS[own] and theirs != own
        if higher or peer:
            bad.append(f"{target} ({theirs})")
    assert not bad, f"{mod} ({own}) imports from a higher or peer layer: {', '.join(bad)}"


def test_one_atomic_writer():
    """Files are written under a temporary name and renamed into place by one function
    (``roadest.artifact_files.atomic_path``): no other module calls ``os.replace`` or ``os.rename``."""
    callers = set()
    for mod, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            f = node.func if isinstance(node, ast.Call) else None
            if (
                isinstance(f, ast.Attribute)
                and f.attr in ("replace", "rename")
                and isinstance(f.value, ast.Name)
                and f.value.id == "os"
            ):
                callers.add(mod)
    assert callers - set(WRITERS) <= {"roadest.artifact_files"}, (
        f"atomic writes outside roadest.artifact_files: {sorted(callers)}"
    )
    assert set(WRITERS) <= callers, f"struck off WRITERS: {sorted(set(WRITERS) - callers)}"
