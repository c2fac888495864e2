"""The GLSL library: every shader assembles for desktop GL 3.30 and WebGL2 (GLSL ES 3.00),
validates with glslangValidator, compiles and links in a real GL context, and a broken
shader is a one-line MicropatternsError naming the file and the compiler's first error.

These tests never skip: without glslangValidator or an EGL context they fail with the fix.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from micropatterns.errors import MicropatternsError
from micropatterns.gl import context as gl_context, glsl as gl_glsl

TARGETS = ("gl330", "es300")
LIBRARY = [n for n in gl_glsl.shader_names() if n.endswith(".glsl")]

# plane.frag variants: every mode for both k, and each switch once.
PLANE_VARIANTS = (
    [dict(MP_K=k, MP_MODE=m) for k in (1, 2) for m in range(5)]
    + [dict(MP_K=2, MP_MODE=5, MP_COVARIANCE=1)]
    + [dict(MP_K=k, MP_MODE=2, MP_MIXTURE=0) for k in (1, 2)]
    + [dict(MP_K=2, MP_MODE=2, MP_RAW_MOMENTS=1, MP_MOMENT_AFFINE=1, MP_COVARIANCE=1)]
    + [dict(MP_K=1, MP_MODE=4, MP_RAW_MOMENTS=1, MP_MOMENT_AFFINE=1)]
    + [dict(MP_K=2, MP_MODE=2, MP_SCREEN_DERIVATIVES=1)]
)
# colour_pass.frag (the viewer's ours in two passes, and a key edit's pass): every pass for
# both k, with and without the gradient floor.
COLOUR_PASS_VARIANTS = [dict(MP_K=k, MP_MODE=2, MP_MIXTURE=1, MP_PASS=p, MP_GRADIENT=g)
                        for k in (1, 2) for p in (0, 1, 2) for g in (0, 1)]


def _validator() -> str:
    exe = shutil.which("glslangValidator")
    if exe is None:
        pytest.fail("glslangValidator not found: apt-get install glslang-tools")
    return exe


def _stage_wrapper(name: str) -> str:
    """A fragment stage that includes one library file (and so its own includes)."""
    return f'#include "{name}"\nout vec4 mp_check_out;\nvoid main() {{ mp_check_out = vec4(0.0); }}\n'


def _validate(tmp_path, text: str, stem: str, suffix: str):
    path = tmp_path / f"{stem}{suffix}"
    path.write_text(text)
    r = subprocess.run([_validator(), str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"{path.name}:\n{r.stdout}{r.stderr}"


@pytest.mark.parametrize("target", TARGETS)
def test_library_files_validate(tmp_path, target):
    for name in LIBRARY:
        text, _ = gl_glsl.assemble(_stage_wrapper(name), f"check_{name}", target)
        _validate(tmp_path, text, f"{target}_{name}", ".frag")


@pytest.mark.parametrize("target", TARGETS)
def test_stages_validate(tmp_path, target):
    _validate(tmp_path, gl_glsl.shader_source("quad.vert", target), f"{target}_quad", ".vert")
    for i, d in enumerate(PLANE_VARIANTS):
        text = gl_glsl.shader_source("plane.frag", target, d)
        assert text.splitlines()[0] == gl_glsl.PRELUDES[target].splitlines()[0]
        _validate(tmp_path, text, f"{target}_plane_{i}", ".frag")
    for i, d in enumerate(COLOUR_PASS_VARIANTS):
        _validate(tmp_path, gl_glsl.shader_source("colour_pass.frag", target, d), f"{target}_colour_pass_{i}", ".frag")


@pytest.mark.parametrize("target", TARGETS)
def test_programs_link_in_gl(ctx, target):
    for d in PLANE_VARIANTS:
        prog = gl_context.build_program(ctx, "plane.frag", "quad.vert", target=target, defines=d)
        assert "mp_view_size" in [m for m in prog]
        prog.release()
    for d in COLOUR_PASS_VARIANTS:
        gl_context.build_program(ctx, "colour_pass.frag", "quad.vert", target=target, defines=d).release()
    for name in LIBRARY:
        gl_context.build_program(ctx, fragment_source=_stage_wrapper(name), name=f"check_{name}",
                          target=target).release()


def test_includes_resolved_once_and_prelude():
    text = gl_glsl.shader_source("plane.frag", "es300")
    lines = text.splitlines()
    assert lines[0] == "#version 300 es"
    assert "precision highp float;" in lines[:5] and "precision highp sampler2D;" in lines[:5]
    assert "#include" not in text
    assert len(re.findall(r"^uvec2 mp_pcg2d\(", text, re.M)) == 1   # hash.glsl via tiling and reference
    assert len(re.findall(r"^MpTiles mp_tile_positions\(", text, re.M)) == 1
    # The estimator constants come from estimate.py (one source of truth).
    from micropatterns.core import estimate

    assert f"#define MP_AUTO_MIN_PROBES {estimate.AUTO_MIN_PROBES}" in lines
    assert f"#define MP_MAX_PROBES_PER_PIXEL {estimate.MAX_PROBES_PER_PIXEL}" in lines
    assert f"#define MP_AUTO_CELL_TEXELS {float(estimate.AUTO_CELL_TEXELS)!r}" in lines
    desktop = gl_glsl.shader_source("plane.frag", "gl330", {"MP_MODE": 0})
    assert desktop.splitlines()[0] == "#version 330 core" and "#define MP_MODE 0" in desktop


def test_library_functions_are_prefixed():
    decl = re.compile(r"^(?:[a-zA-Z_]\w*)\s+([a-zA-Z_]\w*)\s*\([^;]*$", re.M)
    for name in gl_glsl.shader_names():
        src = (gl_glsl.SHADER_DIR / name).read_text()
        assert "#version" not in src, name
        for fn in decl.findall(src):
            assert fn == "main" or fn.startswith("mp_"), f"{name}: {fn} is not prefixed mp_"


def test_broken_shader_is_one_line_error(ctx):
    src = '#include "hash.glsl"\nout vec4 o;\nvoid main() { o = vec4(mp_no_such_function(1.0)); }\n'
    with pytest.raises(MicropatternsError) as e:
        gl_context.build_program(ctx, fragment_source=src, name="broken.frag")
    msg = str(e.value)
    assert "\n" not in msg
    assert "broken.frag" in msg and "error" in msg.lower()
    assert "broken.frag:3:" in msg          # the line number mapped back to the file
    with pytest.raises(MicropatternsError) as e:
        gl_context.build_program(ctx, fragment_source='#include "nope.glsl"\n', name="x.frag")
    assert "\n" not in str(e.value) and "nope.glsl" in str(e.value)
    # A missing host define is a compile error naming the file that needs it.
    with pytest.raises(MicropatternsError) as e:
        gl_context.build_program(ctx, fragment_source='#undef MP_MODE\n#include "plane.frag"\n', name="y.frag")
    assert "\n" not in str(e.value) and "plane.frag" in str(e.value)


def test_shader_source_errors():
    with pytest.raises(MicropatternsError):
        gl_glsl.shader_source("missing.glsl")
    with pytest.raises(MicropatternsError):
        gl_glsl.shader_source("plane.frag", target="gl120")
