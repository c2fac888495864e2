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
  examples and folded colour map, for the same three readers — and the GLSL ES files of its
  passes (``gpu-*.frag``, ``gpu-*.vert``, ``gpu-*.glsl``), which ``gpu-sources.js`` reads
  beside it and from which a bake with the wgsl target derives their WGSL
  (:mod:`micropatterns.export.gpu_wgsl`).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["BIN_JS", "GPU_BUILD_JS", "bin_js_path", "bin_js", "example_page", "gpu_build_files", "gpu_build_paths",
           "webgpu_page"]

#: The decoder's file name in a bake (beside ``manifest.json``) and in the viewer.
BIN_JS = "micropatterns-bin.js"
#: The GPU build's entry module (it imports the other ``gpu-*.js`` files beside it).
GPU_BUILD_JS = "gpu-build.js"
#: The kinds of file of the GPU build: its ES modules and its passes' GLSL ES.
GPU_BUILD_SUFFIXES = (".js", ".frag", ".vert", ".glsl")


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


def gpu_build_paths() -> dict[str, Path]:
    """The GPU build's files (package data ``gpu_build/``), file name -> path, sorted:
    :data:`GPU_BUILD_JS`, the modules it imports and the GLSL ES files of their passes, to be
    served from one folder (``gpu-sources.js`` fetches the shaders beside itself)."""
    folder = Path(__file__).with_name("gpu_build")
    return {p.name: p for p in sorted(folder.glob("gpu-*")) if p.suffix in GPU_BUILD_SUFFIXES}


def gpu_build_files() -> dict[str, bytes]:
    """The bytes of :func:`gpu_build_paths`' modules, by file name."""
    return {name: p.read_bytes() for name, p in gpu_build_paths().items()}
