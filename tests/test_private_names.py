"""A module's ``_name`` is its own: no module of the package imports another's private name
(``from .x import _y``) or reads it through the module (``x._y``). What one module needs from
another is a public name of it; the allow-list holds the exceptions, each with its reason."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "micropatterns"

#: "importing module: name" -> why it may. At most MAX_ALLOWED.
ALLOWED: dict[str, str] = {}
MAX_ALLOWED = 5


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_uses(path: Path, text: str) -> list[str]:
    """``module: name`` for each private name of another module of the package that the
    module ``path`` (of source ``text``) imports or reads as ``module._name``."""
    tree = ast.parse(text)
    own = path.relative_to(SRC).with_suffix("").as_posix().replace("/", ".")
    modules, out = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("micropatterns")):
            for alias in node.names:
                if _private(alias.name):
                    out.append(f"{own}: {'.' * node.level}{node.module or ''}.{alias.name}")
                else:   # it may be a module, whose private names are read as attributes
                    modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            modules |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.startswith("micropatterns")}
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and _private(node.attr) and isinstance(node.value, ast.Name)
                and node.value.id in modules):
            out.append(f"{own}: {node.value.id}.{node.attr}")
    return out


def test_no_private_name_crosses_a_module():
    assert len(ALLOWED) <= MAX_ALLOWED and all(ALLOWED.values())
    found = [u for p in sorted(SRC.rglob("*.py")) for u in private_uses(p, p.read_text())]
    extra = [u for u in found if u not in ALLOWED]
    assert extra == [], ("private names imported across modules (make the name public where it is "
                         "defined, or drop the use):\n" + "\n".join(extra))


def test_a_private_import_is_found():
    """The scan can fail: both forms are found, at any depth; public names, dunders and
    outside packages' private names are not."""
    text = ("import numpy as np\nfrom ..io import images\nfrom .cache import Cache, _pictures\n"
            "from numpy.lib import _utils\n\n"
            "def f():\n    from ..io.atomic import _label, __all__\n    return images._size(np._x), images.read_image\n")
    assert private_uses(SRC / "viewer" / "x.py", text) == [
        "viewer.x: .cache._pictures", "viewer.x: ..io.atomic._label", "viewer.x: images._size"]
