"""The standalone GLSL include of a bake (micropatterns.glsl, micropatterns_es300.glsl).

Both variants validate with glslangValidator (fragment and, without the derivative
overloads, vertex stage); the GLSL 3.30 one compiles in moderngl with a tiny main and
renders the same pixels as the library's own renderer (GPURenderer) on the same textures.
Never skips: without glslangValidator or an EGL context the tests fail with the fix.
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError
from micropatterns.export import include as bake_glsl
from micropatterns.export.bake import bake_arrays, write_bake
from micropatterns.export.load import load_bake
from micropatterns.gl import glsl as gl_glsl, pattern as gl_pattern, renderer as gl_renderer
from micropatterns.presets import load_preset
from micropatterns.scene import SweepView

VERSIONS = {"glsl": "#version 330 core\n", "es300": "#version 300 es\n"}

# Every entry point, so the validator type-checks each.
FRAGMENT_MAIN = """
out vec4 check_out;
void main()
{
    vec2 uv = gl_FragCoord.xy / 64.0;
    vec3 c = mp_filtered(uv) + mp_naive(uv) + mp_unfiltered(uv)
           + mp_filtered_grad(uv, vec2(0.01, 0.0), vec2(0.0, 0.01)) + mp_naive_grad(uv, vec2(0.01), vec2(0.0, 0.02));
    check_out = vec4(mp_linear_to_srgb(c), 1.0);
}
"""
VERTEX_MAIN = """
in vec2 corner;
out vec3 colour;
void main()
{
    colour = mp_filtered_grad(corner, vec2(0.01, 0.0), vec2(0.0, 0.01));
    gl_Position = vec4(corner, 0.0, 1.0);
}
"""


@pytest.fixture(scope="module")
def camo():
    return load_preset("camo", 32)


@pytest.fixture(scope="module")
def green():
    return load_preset("green", 32)


def _validator() -> str:
    exe = shutil.which("glslangValidator")
    if exe is None:
        pytest.fail("glslangValidator not found: apt-get install glslang-tools")
    return exe


def _validate(tmp_path, text: str, name: str):
    path = tmp_path / name
    path.write_text(text)
    r = subprocess.run([_validator(), str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"{name}:\n{r.stdout}{r.stderr}"


def _realtime(pattern):
    """``pattern`` with the real-time estimator, as ``micropatterns bake`` writes it (split and
    the gradient floor on: the include's header defines MP_SPLIT and MP_GRADIENT itself)."""
    import copy

    p = copy.copy(pattern)
    p.estimator = pattern.estimator.with_(probes=1, max_aniso=4, split=2, gradient=True)
    return p


@pytest.mark.parametrize("which", ["camo", "green", "camo_raw", "camo_realtime"])
@pytest.mark.parametrize("target", ["glsl", "es300"])
def test_include_validates(tmp_path, which, target, camo, green):
    pattern = ({"camo": camo, "green": green}.get(which) or (_realtime(camo) if which == "camo_realtime" else None)
               or load_preset("camo", 16, form="raw"))
    manifest, _ = bake_arrays(pattern)
    inc = bake_glsl.include_source(manifest, target)
    lines = inc.splitlines()
    assert not any(ln.lstrip().startswith("#include") for ln in lines)
    # Not even in a comment: engines scan the whole text for it (tests/export/test_bake_targets.py).
    assert "#version" not in inc
    assert ("precision highp float;" in inc) == (target == "es300")
    # The only uniforms left are the samplers; the header documents them and the entry points.
    uniforms = [ln.split()[1:3] for ln in lines if ln.startswith("uniform ")]
    assert sorted(n for _, n in uniforms) == ["mp_covariance;", "mp_moments;", "mp_table;"]
    assert all(t == "sampler2D" for t, _ in uniforms)
    head = inc.split("#ifndef MP_PROBES")[0]
    for word in ("mp_moments", "mp_table", "mp_filtered(vec2 uv)", "mp_filtered_grad(vec2 uv, vec2 dx, vec2 dy)",
                 "mp_unfiltered", "MP_PROBES", "CLAMP_TO_EDGE", "LINEAR_MIPMAP_LINEAR"):
        assert word in head, word
    assert f"#define MP_K {manifest['channels']}" in inc
    assert f"#define MP_RAW_MOMENTS {int(which == 'camo_raw')}" in inc
    assert "MP_MODE" not in inc          # plane.frag's switch is not part of the library
    _validate(tmp_path, VERSIONS[target] + inc + FRAGMENT_MAIN, f"{which}_{target}.frag")
    _validate(tmp_path, VERSIONS[target] + "#define MP_NO_DERIVATIVES\n" + inc + VERTEX_MAIN,
              f"{which}_{target}.vert")


def test_header_states_the_gpu_default(camo):
    """Every header line that speaks of the GPU default names REALTIME's probes and
    anisotropy cap."""
    import re

    from micropatterns.core.settings import REALTIME

    head = bake_glsl.include_source(bake_arrays(camo)[0]).split("#ifndef MP_PROBES")[0]
    lines = [ln for ln in head.splitlines() if "GPU default" in ln]
    assert lines, head
    for ln in lines:
        assert re.search(rf"MP_PROBES {REALTIME.probes}\b", ln), ln
        assert re.search(rf"MP_MAX_ANISO {REALTIME.max_aniso}\b", ln), ln
    # "seed" in the header is the tiling's random seed only; the estimator is the paper's.
    assert "the paper's estimator" in head and "the seed's" not in head


def _render_include(ctx, pattern, source: str, view: SweepView) -> np.ndarray:
    """The include with a tiny main (the sweep's footprints) on GPUPattern's textures."""
    gp = gl_pattern.GPUPattern(pattern, ctx)
    main = f"""
out vec4 check_out;
void main()
{{
    float step = {view.footprint!r} / {float(view.side)!r};
    vec2 uv = vec2(gl_FragCoord.x, {float(view.height)!r} - gl_FragCoord.y) * step;
    check_out = vec4(MP_ENTRY, 1.0);
}}
"""
    prog = ctx.program(vertex_shader=gl_glsl.shader_source("quad.vert"), fragment_shader=source + main)
    fbo = ctx.framebuffer(color_attachments=[ctx.texture((view.width, view.height), 4, dtype="f4")])
    try:
        fbo.use()
        gp.bind(prog)
        ctx.vertex_array(prog, []).render(vertices=3)
        a = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32)
        return a.reshape(view.height, view.width, 4)[::-1, :, :3]
    finally:
        fbo.color_attachments[0].release()
        fbo.release()
        prog.release()
        gp.release()


@pytest.mark.parametrize("which", ["camo", "green", "camo_correlated", "camo_realtime"])
def test_include_renders_like_the_library(ctx, which, camo, green):
    pattern = ({"camo": camo, "green": green}.get(which) or (_realtime(camo) if which == "camo_realtime" else None)
               or load_preset("camo", 32, estimator=EstimatorSettings(colour_filter="correlated")))
    manifest, _ = bake_arrays(pattern)
    inc = bake_glsl.include_source(manifest, "glsl")
    # A correlated bake's include reads the covariance pyramid; a diagonal one does not.
    assert f"#define MP_CORRELATED {int(which == 'camo_correlated')}" in inc
    assert f"#define MP_COVARIANCE {int(which == 'camo_correlated')}" in inc
    renderer = gl_renderer.GPURenderer(gl_pattern.GPUPattern(pattern, ctx))
    try:
        for fp in (0.5, 3.0, 12.0):
            view = SweepView(fp, 24, 16, pattern.field.side)
            cases = [
                ("", "mp_unfiltered(uv)", renderer.render(view, "unfiltered")),
                # default probes: the bake's (the pattern's), as the renderer's default
                ("", "mp_filtered_grad(uv, vec2(step, 0.0), vec2(0.0, step))", renderer.render(view, "filtered")),
                ("#define MP_PROBES 1\n", "mp_filtered_grad(uv, vec2(step, 0.0), vec2(0.0, step))",
                 renderer.render(view, "filtered", probes=1)),
                ("#define MP_PROBES 2\n", "mp_naive_grad(uv, vec2(step, 0.0), vec2(0.0, -step))",
                 renderer.render(view, "naive", probes=2)),
            ]
            for defs, entry, want in cases:
                src = "#version 330 core\n" + defs + f"#define MP_ENTRY {entry}\n" + inc
                got = _render_include(ctx, pattern, src, view)
                err = float(np.max(np.abs(got - want)))
                # constants fold where uniforms do not: float32 rounding only
                assert err < 1e-4, (which, fp, defs, entry, err)
    finally:
        renderer.release()


def test_bake_dir_holds_both_includes(camo, tmp_path):
    out = write_bake(camo, tmp_path / "b").path
    manifest, _ = load_bake(out)
    assert manifest["shaders"]["glsl"] == "micropatterns.glsl"
    assert manifest["shaders"]["targets"] == ["glsl", "es300"]
    for target in bake_glsl.DEFAULT_TARGETS:
        name = bake_glsl.INCLUDE_FILES[target]
        assert manifest["shaders"][target] == name
        assert (out / name).read_text(encoding="utf-8") == bake_glsl.include_source(manifest, target)
    # The translated targets are written only when asked for (they need external tools).
    assert not {"wgsl", "hlsl"} & set(manifest["shaders"])
    assert (out / manifest["shaders"]["example"]).is_file()


def test_include_values_come_from_the_manifest(camo):
    manifest, _ = bake_arrays(camo)
    inc = bake_glsl.include_source(manifest, "glsl")
    assert f"const uint mp_seed_mix = {manifest['tiling']['seed_mix']}u;" in inc
    assert f"const float mp_side = {float(manifest['example_side'])!r};" in inc
    n = max(len(ax["sigmas"]) for ax in manifest["colour_table"]["axes"])
    assert f"#define MP_MAX_COPIES {n}" in inc
    other = load_preset("camo", 32, seed=5)
    assert bake_glsl.include_source(bake_arrays(other)[0], "glsl") != inc


def test_library_and_generator_in_step(camo, monkeypatch):
    manifest, _ = bake_arrays(camo)
    real = bake_glsl.include_constants

    def missing(m):
        c = real(m)
        del c["mp_tile_scale"]
        return c

    monkeypatch.setattr(bake_glsl, "include_constants", missing)
    with pytest.raises(MicropatternsError, match="mp_tile_scale"):
        bake_glsl.include_source(manifest)

    monkeypatch.setattr(bake_glsl, "include_constants", lambda m: dict(real(m), mp_gone=1.0))
    with pytest.raises(MicropatternsError, match="mp_gone"):
        bake_glsl.include_source(manifest)
    with pytest.raises(MicropatternsError, match="glsl or es300"):
        bake_glsl.include_source(manifest, "gl450")


def test_override_block_and_lists_come_from_the_settings_table(camo):
    """The include's #ifndef block, its uniform -> define names and the three.js module's
    OVERRIDES list are SETTINGS' override column, with the bake's values: a setting added to
    the table (the material's mapping, say) reaches all three, and JS cannot drift."""
    import re

    from micropatterns.core.settings import REALTIME, SETTINGS
    from micropatterns.export.bake import FORMAT, MANIFEST, VERSION
    from micropatterns.export.three import three_files

    names = [s.override for s in SETTINGS if s.override]
    p = _realtime(camo)
    manifest = bake_arrays(p)[0]
    src = bake_glsl.include_source(manifest, "glsl")
    assert re.findall(r"^#ifndef (MP_\w+)$", src, re.M)[:len(names)] == names
    got = {}
    for name in names:
        # Up to the next #ifndef; a derivative switch's last #define is its #else branch.
        block = src.split(f"#ifndef {name}\n", 1)[1].split("\n#ifndef ", 1)[0]
        got[name] = int(re.findall(rf"^#define {name} (\d+)$", block, re.M)[-1])
    assert got == p.estimator.overrides() == REALTIME.overrides()
    consts = bake_glsl.include_constants(manifest)
    assert {u: consts[u] for u in p.estimator.uniforms()} == {s.uniform: s.override for s in SETTINGS if s.uniform}
    module = three_files(FORMAT, VERSION, MANIFEST)["three/mp-bake.js"].decode("utf-8")
    listed = re.search(r"^export const OVERRIDES = \[(.*)\];$", module, re.M).group(1)
    assert re.findall(r"'(\w+)'", listed) == names


def test_the_example_page_defines_only_the_table_overrides():
    """The example page's query options set include overrides by name (probes= -> MP_PROBES):
    each is one of SETTINGS' override column."""
    import re

    from micropatterns.core.settings import SETTINGS
    from micropatterns.export.web import example_page

    defined = set(re.findall(r"#define (MP_\w+) \$\{", example_page().decode("utf-8")))
    assert defined and defined <= {s.override for s in SETTINGS if s.override}
