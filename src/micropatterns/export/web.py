"""The web files of a bake with ``.bin`` files: the example page and the ``.bin`` decoder.

* ``example/index.html`` — a self-contained WebGL2 page (package data
  ``example_page/index.html``) that loads ``../manifest.json``, the ``.bin`` files and
  ``../micropatterns_es300.glsl`` and renders the plane.
* ``example/webgpu.html`` — the same view drawn by raw WebGPU (package data
  ``example_page/webgpu.html``) with ``../micropatterns.wgsl``, for a bake with the ``wgsl``
  target.
* ``micropatterns-bin.js`` (:data:`BIN_JS`) — an ES module (package data ``bin_texels.js``):
  ``texels(bytes, entry)`` gives a ``.bin`` file's texels in every encoding of the manifest
  (:mod:`micropatterns.export.encodings`), as the typed array WebGL uploads. The example
  page, the three.js module and the viewer (which serves the same file) import it: one
  decoder for every browser reader.
* ``gpu-build.js`` and the ``gpu-*.js`` modules it imports (package data ``gpu_build/``,
  :func:`gpu_build_files`) — the GPU build of a pattern's textures in WebGL2 from its
  examples and folded colour map, for the same three readers — with ``gpu-sources.js``, the
  GLSL ES of its passes generated from the folder's ``gpu-*.frag``, ``gpu-*.vert`` and
  ``gpu-*.glsl`` files (:mod:`micropatterns.export.gpu_sources`; a bake with the wgsl target
  derives their WGSL from the same files, :mod:`micropatterns.export.gpu_wgsl`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .gpu_sources import SOURCES_JS, gpu_sources_js

__all__ = ["BIN_JS", "GPU_BUILD_JS", "bin_js_path", "bin_js", "example_page", "gpu_build_files", "gpu_build_readers",
           "webgpu_page"]

#: The decoder's file name in a bake (beside ``manifest.json``) and in the viewer.
BIN_JS = "micropatterns-bin.js"
#: The GPU build's entry module (it imports the other ``gpu-*.js`` files beside it).
GPU_BUILD_JS = "gpu-build.js"


def bin_js_path() -> Path:
    """The package data file of :data:`BIN_JS`."""
    return Path(__file__).with_name("bin_texels.js")


def bin_js() -> bytes:
    """The bytes of :data:`BIN_JS`, the same for every bake."""
    return bin_js_path().read_bytes()


def example_page(name: str = "index.html") -> bytes:
    """The bake's ``example/index.html`` (package data ``example_page/index.html``), or
    another page of that folder."""
    return (Path(__file__).with_name("example_page") / name).read_bytes()


def webgpu_page() -> bytes:
    """The bake's ``example/webgpu.html`` (package data ``example_page/webgpu.html``)."""
    return example_page("webgpu.html")


def gpu_build_readers() -> dict[str, Callable[[], bytes]]:
    """The GPU build's modules, file name -> a function giving their bytes now, sorted, to be
    served from one folder: :data:`GPU_BUILD_JS` and the modules it imports (package data
    ``gpu_build/*.js``), and the generated :data:`~.gpu_sources.SOURCES_JS` (the passes' GLSL
    ES; their files are not served: the page needs only the module)."""
    folder = Path(__file__).with_name("gpu_build")
    readers = {p.name: p.read_bytes for p in folder.glob("gpu-*.js")}
    readers[SOURCES_JS] = gpu_sources_js
    return dict(sorted(readers.items()))


def gpu_build_files() -> dict[str, bytes]:
    """The bytes of :func:`gpu_build_readers`' modules, by file name."""
    return {name: read() for name, read in gpu_build_readers().items()}
