"""moderngl is imported in one place, ``gl.context.import_moderngl``, whose error says what is
missing: the package (the runtime lock of `make demo` leaves it out), not a system library."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import micropatterns
from micropatterns.errors import MicropatternsError
from micropatterns.gl import context as gl_context

SRC = Path(micropatterns.__file__).parent


def _moderngl_imports(tree: ast.AST):
    """The nodes of ``tree`` that import moderngl, with the function each one is in."""
    def walk(node, func):
        for child in ast.iter_child_nodes(node):
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.level == 0:
                names = [child.module or ""]
            if any(n.split(".")[0] == "moderngl" for n in names):
                yield func, child.lineno
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            yield from walk(child, inner)
    yield from walk(tree, None)


def test_every_moderngl_import_goes_through_the_helper():
    found = {}
    for path in sorted(SRC.rglob("*.py")):
        for func, line in _moderngl_imports(ast.parse(path.read_text(encoding="utf-8"))):
            found[f"{path.relative_to(SRC)}:{line}"] = func
    assert list(found.values()) == ["import_moderngl"], (
        f"import moderngl through micropatterns.gl.context.import_moderngl, not directly: {found}")
    assert next(iter(found)).startswith("gl/context.py:")


def test_missing_moderngl_is_the_install_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "moderngl", None)       # what `import` sees without the package
    for call in (gl_context.import_moderngl, gl_context.create_context):
        with pytest.raises(MicropatternsError) as e:
            call()
        assert str(e.value) == gl_context.NO_MODERNGL


def test_the_helper_returns_the_module():
    import moderngl

    assert gl_context.import_moderngl() is moderngl
