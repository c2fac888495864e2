"""The slope pair in every target: an all-targets bake of a shiny preset has the slope entry
points in GLSL, WGSL (validated by Chromium's WebGPU, Tint) and HLSL (a real HLSL front end), and
its params include threads the slope textures only into the functions that read them."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest
from webgpu import assert_valid_wgsl

from micropatterns.core.settings import REALTIME
from micropatterns.errors import MicropatternsError
from micropatterns.export import targets as mp_targets
from micropatterns.export.bake import write_bake
from micropatterns.export.resource_params import PARAMS, SLOPE_PARAMS
from micropatterns.presets import load_preset

SLOPE_FNS = ("mp_filtered_slopes", "mp_filtered_normal", "mp_filtered_roughness", "mp_ggx_anisotropic",
             "mp_ggx_isotropic", "mp_engine_roughness", "mp_three_anisotropy")


@pytest.fixture(scope="module")
def bake(tmp_path_factory):
    out = tmp_path_factory.mktemp("shiny") / "bake"
    return write_bake(load_preset("shiny-stone", 32, estimator=REALTIME), out, dtype="float16",
                      targets=("glsl", "es300", "wgsl", "hlsl")).path


def test_wgsl_with_a_slope_pair_validates(bake, tmp_path, playwright_session, serve):
    wgsl = (bake / "micropatterns.wgsl").read_text()
    params = (bake / "micropatterns_params.wgsl").read_text()
    assert_valid_wgsl(playwright_session, serve, tmp_path, {"wgsl": wgsl, "params": params})
    for fn in SLOPE_FNS:
        assert re.search(rf"^fn {fn}\(", wgsl, re.M), fn
    assert re.search(r"^fn mp_filtered_slopes\(\w+: vec2<f32>, \w+: vec2<f32>, \w+: vec2<f32>, "
                     r"\w+: ptr<function, vec2<f32>>, \w+: ptr<function, vec3<f32>>\) \{$", wgsl, re.M)
    assert "var mp_slope_moments_t: texture_2d<f32>;" in wgsl and "mp_slope_covariance_s" in wgsl
    head = wgsl.split("\n\n")[0]
    assert "mp_filtered_normal" in head and "mp_slope_moments" in head
    # The params include: the colour's entry points keep their parameters, the slope pair's take its own.
    colour = ", ".join(PARAMS["wgsl"])
    slopes = ", ".join(SLOPE_PARAMS["wgsl"])
    assert re.search(rf"^fn mp_filtered\({re.escape(colour)}, \w+: vec2<f32>\) -> vec3<f32>", params, re.M)
    assert re.search(rf"^fn mp_filtered_normal\({re.escape(slopes)}, \w+: vec2<f32>", params, re.M)
    assert not re.search(r"^fn mp_filtered_grad\([^)]*mp_slope", params, re.M)
    assert re.search(r"^fn mp_ggx_isotropic\(\w+: vec3<f32>", params, re.M)   # reads no texture


def test_hlsl_with_a_slope_pair_compiles(bake, tmp_path):
    hlsl = (bake / "micropatterns.hlsl").read_text()
    for fn in SLOPE_FNS:
        assert re.search(rf"^\w+ {fn}\(", hlsl, re.M), fn
    assert "void mp_filtered_slopes(float2 uv, float2 dx, float2 dy, out float2 mean, out float3 cov)" in hlsl
    main = ("float4 main(float4 pos : SV_Position) : SV_Target {\n"
            "    float2 uv = pos.xy / 64.0;\n"
            "    float3 n = mp_filtered_normal(uv, ddx(uv), ddy(uv));\n"
            "    return float4(mp_filtered(uv) + n, mp_filtered_roughness(uv, ddx(uv), ddy(uv), 0.4));\n}\n")
    (tmp_path / "a.hlsl").write_text(hlsl + main, encoding="utf-8")
    exe = shutil.which("glslangValidator")
    assert exe, "glslangValidator not found: apt-get install glslang-tools"
    r = subprocess.run([exe, "-D", "-V", "-S", "frag", "-e", "main", str(tmp_path / "a.hlsl"), "-o",
                        str(tmp_path / "a.spv")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    unity = (bake / "unity" / "MicropatternNode.hlsl").read_text()
    assert "#define mp_slope_moments_s samplermp_slope_moments_t" in unity


def test_a_lost_slope_entry_point_is_refused(monkeypatch):
    """The signature check covers the slope pair's entry points (the tools' output changing)."""
    text = "fn mp_filtered_normal(uv: vec2<f32>) -> vec3<f32> {\n"
    with pytest.raises(MicropatternsError, match="mp_filtered_slopes"):
        mp_targets._check_signatures(text, "wgsl", slopes=True)
