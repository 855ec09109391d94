"""roadest's own estimator modules and what each registers, read from their syntax trees
(the literal arguments of their ``@register(...)`` decorators): the registry knows every
built-in estimator's name, module and declared properties without importing any of them."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIELDS = ("sensors", "oracle", "optional", "fit_from", "reference")
"""The keyword arguments of ``register`` after the name, in its order."""


@functools.cache
def declared() -> dict[str, dict]:
    """Built-in estimator name -> ``{"module": ..., "sensors": ..., "oracle": ...,
    "optional": ..., "fit_from": ..., "reference": ...}`` as its decorator declares them
    (defaults where it gives none), in the order of the modules' names."""
    out = {}
    for path in sorted(HERE.glob("*.py")):
        if path.name.startswith("_"):
            continue
        module = f"{__package__}.{path.stem}"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                continue
            for dec in node.decorator_list:
                if isinstance(dec, ast.Call) and getattr(dec.func, "id", None) == "register":
                    args = [ast.literal_eval(a) for a in dec.args]
                    kw = {k.arg: ast.literal_eval(k.value) for k in dec.keywords}
                    kw |= dict(zip(FIELDS, args[1:]))
                    spec = {"sensors": (), "oracle": False, "optional": (), "fit_from": None}
                    out[args[0]] = {"module": module, **spec, "reference": False, **kw}
    return out
