"""The viewer's page is ES modules without a build step: index.html loads one module,
viewer.js, whose imports reach every script of the folder (and the bakes' .bin decoder at
/micropatterns-bin.js, and the GPU build's colour table modules at /gpu-table.js,
/gpu-passes.js and /gpu-weights.js); each module is at most 300 lines, imports only names its source
exports, the imports form no cycle, every export has its JSDoc, and the server sends each with
a JavaScript type (a browser refuses a module script of another type)."""

from __future__ import annotations

import re

import pytest

from micropatterns.export.web import gpu_build_files
from micropatterns.viewer import cache as viewer_cache, server as viewer_server

STATIC = viewer_server.VIEWER_DIR
MAX_LINES = 300
_IMPORT = re.compile(r'^import \{([^}]*)\} from "([^"]+)";$', re.M)
_EXPORT = re.compile(r"^export (?:async function|function|const|let) ([\w$]+)", re.M)


def modules() -> dict[str, str]:
    return {p.name: p.read_text(encoding="utf-8") for p in sorted(STATIC.glob("*.js"))}


def imports(text: str) -> list[tuple[str, list[str]]]:
    """``(source, names)`` of each import, names as the source spells them (before ``as``)."""
    return [(src, [n.split(" as ")[0].strip() for n in names.split(",") if n.strip()])
            for names, src in _IMPORT.findall(text)]


def test_index_loads_one_module():
    html = (STATIC / "index.html").read_text(encoding="utf-8")
    assert re.findall(r"<script[^>]*>", html) == ['<script type="module" src="/viewer.js">']


def test_imports_reach_every_module_without_cycles():
    mods = modules()
    graph = {name: [src.removeprefix("./") for src, _ in imports(text) if src.startswith("./")]
             for name, text in mods.items()}
    assert all(dep in mods for deps in graph.values() for dep in deps), graph
    seen, order = set(), []

    def visit(name, path):
        assert name not in path, f"import cycle: {' -> '.join([*path, name])}"
        if name in seen:
            return
        for dep in graph[name]:
            visit(dep, [*path, name])
        seen.add(name)
        order.append(name)

    visit("viewer.js", [])
    assert seen == set(mods), f"not imported by the page: {set(mods) - seen}"
    # The bake's own decoder and the GPU build's colour table (live_table.js: its weights made
    # once for two builders), served from the package's files at the root, are the imports from outside.
    outside = {src for text in mods.values() for src, _ in imports(text) if not src.startswith("./")}
    assert outside == {f"/{viewer_server.BIN_JS}", "/gpu-passes.js", "/gpu-table.js", "/gpu-weights.js"}


def test_each_module_is_small_and_imports_what_its_source_exports():
    mods = modules()
    exported = {name: set(_EXPORT.findall(text)) for name, text in mods.items()}
    for name, text in mods.items():
        lines = text.count("\n")
        assert lines <= MAX_LINES, f"{name} is {lines} lines: at most {MAX_LINES}"
        # A module, not a classic script in a closure (modules are strict without "use strict").
        assert not re.search(r"^\(\(\) => \{", text, re.M) and '"use strict"' not in text, name
        for src, names in imports(text):
            if src.startswith("./"):
                missing = set(names) - exported[src[2:]]
                assert not missing, f"{name} imports {missing} that {src} does not export"
        for fn in _EXPORT.findall(text):
            # Each export says what it is for (JSDoc, as the three.js module's).
            at = re.search(rf"^export (?:async function|function|const|let) {re.escape(fn)}(?![\w$])", text, re.M)
            before = text[: at.start()]
            assert before.rstrip().endswith("*/"), f"{name}: export {fn} has no JSDoc"
        # The modules talk through imports; window holds only the tests' interfaces.
        assert set(re.findall(r"window\.(\w+)", text)) <= {"mpViewer", "mpDesign", "devicePixelRatio"}, name


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    cache = viewer_cache.Cache(tmp_path_factory.mktemp("modules") / "cache", preset_size=16)
    srv = viewer_server.ViewerServer(cache, cache.preset("rings"), port=0).start()
    try:
        yield srv
    finally:
        srv.close()


def test_served_as_javascript(server):
    import http.client

    gpu = gpu_build_files()   # with the generated gpu-sources.js: the bytes a bake holds
    assert "gpu-sources.js" in gpu
    for name in [*modules(), viewer_server.BIN_JS, *gpu]:
        c = http.client.HTTPConnection("127.0.0.1", server.server_address[1], timeout=30)
        c.request("GET", f"/{name}")
        r = c.getresponse()
        body = r.read()
        assert r.status == 200, name
        assert re.match(r"(text|application)/javascript", r.getheader("Content-Type")), name
        if name in gpu:
            assert body == gpu[name]
        elif name != viewer_server.BIN_JS:
            assert body == (STATIC / name).read_bytes()
