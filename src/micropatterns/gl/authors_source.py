"""The authors' WebGL2 demo shaders, read at run time and patched to run in moderngl.

The baseline ``--baseline authors`` runs the public demo of Grenier et al. (PG 2022,
Apache-2.0) as it is. Its files are never copied into this project: they are read from a
folder at run time, found as the first of

1. an explicit directory (``micropatterns evaluate --authors-demo DIR``),
2. the environment variable :data:`DEMO_ENV`,
3. ``<repo>/../shared/reference/authors-demo`` (:data:`DEFAULT_DEMO_DIR`),

and changed only by the named textual :data:`PATCHES` below (each an exact ``old -> new``
replacement that fails loudly when its ``old`` text is not found the expected number of
times, so a changed demo is reported, never half-patched). ``docs/authors-baseline.md``
lists every patch.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import MicropatternsError
from ..io.files import read_bounded

#: The environment variable naming the demo folder.
DEMO_ENV = "MICROPATTERNS_AUTHORS_DEMO"
#: Where the demo is looked for when neither an option nor the variable names it.
DEFAULT_DEMO_DIR = Path(__file__).resolve().parents[3].parent / "shared" / "reference" / "authors-demo"
#: Bytes of one of the authors' shader files at most (each is a few KB).
MAX_SOURCE_BYTES = 2**20
#: The demo files the baseline reads.
DEMO_FILES = ("micro_patterns.frag", "mipmap_compact.frag", "gauss_blur.frag", "copy_tex.frag",
              "implicit_quad.vert")


@dataclass(frozen=True)
class Patch:
    """One named textual change of one demo file: ``old`` must occur exactly ``count`` times."""

    name: str
    file: str      # a DEMO_FILES name, or "*" for every file
    old: str
    new: str
    why: str
    count: int = 1


_POINT_FETCH = "\tvec4 n{i} = textureGrad(TU_noises, uv{i}, duvdx, duvdy);\n"
_POINT_FETCH_NEW = ("\tvec4 n{i} = (mp_point_sample != 0) ? textureLod(TU_noises, uv{i}, 0.0)"
                    " : textureGrad(TU_noises, uv{i}, duvdx, duvdy);\n")

#: Every change made to the demo's text, in order (applied after CRLF -> LF).
PATCHES = (
    Patch("glsl330", "*", "#version 300 es", "#version 330",
          "desktop GLSL 3.30 for moderngl's core-profile context instead of GLSL ES 3.00 (the precision "
          "qualifiers stay; desktop GLSL accepts and ignores them)"),
    Patch("point_sample_uniform", "micro_patterns.frag", "uniform float aniso_level;\n",
          "uniform float aniso_level;\nuniform int mp_point_sample; // patch: 1 = level-0 point samples\n",
          "a switch for the ground-truth mode (0, the default, leaves the shader as the authors wrote it)"),
    Patch("point_sample_fetches", "micro_patterns.frag",
          "".join(_POINT_FETCH.format(i=i) for i in (1, 2, 3)),
          "".join(_POINT_FETCH_NEW.format(i=i) for i in (1, 2, 3)),
          "in the ground-truth mode the three tile fetches of Tile_n_blend_NoAniso read level 0 (bilinear "
          "point samples of their tiling): the level-0 variance is 0, so the colour lookup takes layer 0"),
    Patch("naive_output", "micro_patterns.frag",
          "\t\tcase 2:\n\t\t\treturn vec3(uv_cm.y);\n",
          "\t\tcase 2:\n\t\t\treturn vec3(uv_cm.y);\n"
          "\t\tcase 3: // patch: naive, the colour of the estimated mean\n"
          "\t\t\treturn texture(TU_cm,vec3(uv_cm,0.0)).rgb;\n",
          "render_out 3: the naive MIP of their scheme, colour-map layer 0 at the estimated mean"),
)

#: The patches of their fragment stage on our perspective cameras (``bench --backend gpu``,
#: :mod:`micropatterns.gl.authors_camera`), applied after :data:`PATCHES`: ``tc`` becomes a
#: global that a wrapper ``main`` sets per pixel from our camera (``scene.glsl``), then calls
#: theirs, renamed.
CAMERA_PATCHES = (
    Patch("camera_tc", "micro_patterns.frag", "in vec2 tc;\n",
          "vec2 tc; // patch camera_tc: set per pixel from our camera by the wrapper main\n",
          "tc is no longer interpolated from a vertex stage: the wrapper main appended after their text "
          "sets it to the plane's uv (example periods) of our camera's ray through the pixel (scene.glsl)"),
    Patch("camera_main", "micro_patterns.frag", "void main()\n{\n\tvec3 texel",
          "void mp_authors_main()\n{\n\tvec3 texel",
          "their main, renamed, is called by the wrapper main once tc is set; its body is unchanged, so "
          "their dFdx/dFdy(uv) are the screen derivatives of our camera's uv"),
)

def demo_dir(explicit=None) -> Path:
    """The demo folder: ``explicit``, else ``$MICROPATTERNS_AUTHORS_DEMO``, else
    :data:`DEFAULT_DEMO_DIR`.

    Raises
    ------
    MicropatternsError
        One line naming the folder looked at, what is missing and the fix.
    """
    if explicit is not None:
        d, how = Path(explicit), "--authors-demo"
    elif os.environ.get(DEMO_ENV):
        d, how = Path(os.environ[DEMO_ENV]), f"${DEMO_ENV}"
    else:
        d, how = DEFAULT_DEMO_DIR, "the default location"
    missing = [f for f in DEMO_FILES if not (d / f).is_file()]
    if missing:
        what = "does not exist" if not d.is_dir() else f"lacks {', '.join(missing)}"
        raise MicropatternsError(
            f"the authors' demo folder {d} ({how}) {what}: pass --authors-demo DIR or set {DEMO_ENV} "
            "to the folder holding micro_patterns.frag, mipmap_compact.frag and gauss_blur.frag of their "
            "WebGL2 demo (sylvainthery/procedural_micro_patterns)"
        )
    return d


def apply_patches(name: str, text: str, patches=PATCHES) -> str:
    """``text`` of demo file ``name`` with CRLF -> LF and every patch of ``patches`` for it.

    Raises
    ------
    MicropatternsError
        A patch whose ``old`` text is not found exactly ``count`` times.
    """
    text = text.replace("\r\n", "\n")
    for p in patches:
        if p.file not in ("*", name):
            continue
        found = text.count(p.old)
        if found != p.count:
            raise MicropatternsError(
                f"the authors' {name} does not match patch {p.name!r}: its text is found {found} time(s), "
                f"expected {p.count}; the demo differs from the commit the patches were written for"
            )
        text = text.replace(p.old, p.new)
    return text


def load_sources(directory=None, patches=PATCHES) -> dict[str, str]:
    """The text of every :data:`DEMO_FILES` entry with ``patches`` applied."""
    d = demo_dir(directory)
    out = {}
    for f in DEMO_FILES:
        try:
            raw = read_bounded(d / f, "a shader source of the authors' demo", MAX_SOURCE_BYTES).decode("utf-8")
        except UnicodeDecodeError as e:
            raise MicropatternsError(f"cannot read the authors' {d / f}: {e}") from None
        out[f] = apply_patches(f, raw, patches)
    return out
