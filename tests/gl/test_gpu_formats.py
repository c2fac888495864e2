"""Storage formats of the GPU backend, measured (run with -s to see the numbers).

Colour RMSE (linear RGB) of the filtered image against the CPU reference, for moment
pyramids stored as f4 / f2 / u1 and colour tables as f4 / f2:

* f16 moments change the RMSE by at most 2 % against f32;
* an f16 table is within 5 % of the f32 table;
* u1 (RGBA8 with per-channel scale/bias, the authors' demo format) is reported, and must
  stay a usable approximation;
* memory: f2 halves and u1 quarters the moment textures; the table of a 256² map is
  ≤ 16 MB as f16 RGBA.
"""

from __future__ import annotations

import numpy as np
import pytest

import micropatterns as mp
from micropatterns.gl import pattern as gl_pattern, renderer as gl_renderer, textures as gl_textures
from micropatterns.render.dispatch import render_cpu
from micropatterns.scene import make_view


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - b) ** 2)))


@pytest.mark.parametrize("name", ["camo", "green"])
def test_format_errors(ctx, name):
    pat = mp.load_preset(name, 64)
    view = make_view("oblique", 64, 48)
    ref = render_cpu(pat, view, "reference", spp=256, seed=0)
    err, mem = {}, {}
    for md in gl_textures.MOMENT_DTYPES:
        for td in gl_textures.TABLE_DTYPES:
            gp = gl_pattern.GPUPattern(pat, ctx, moment_dtype=md, table_dtype=td)
            img = gl_renderer.GPURenderer(gp).render(view, "filtered")
            err[md, td] = rmse(img, ref)
            mem[md, td] = dict(gp.nbytes)
            gp.release()
    print(f"\n{name}: colour RMSE vs CPU reference (linear RGB), oblique 64x48, preset size 64")
    for (md, td), e in err.items():
        print(f"  moments {md} table {td}: {e:.6f} ({e / err['f4', 'f4'] - 1:+.2%})  bytes {mem[md, td]}")
    assert err["f2", "f4"] <= 1.02 * err["f4", "f4"]
    assert err["f2", "f2"] <= 1.02 * err["f4", "f2"]
    assert err["f4", "f2"] <= 1.05 * err["f4", "f4"]
    assert err["f2", "f2"] <= 1.05 * err["f2", "f4"]
    assert err["u1", "f2"] < 4.0 * err["f4", "f2"]
    m4, m2, m1 = (mem[d, "f2"]["moments"] for d in gl_textures.MOMENT_DTYPES)
    assert m2 * 2 == m4 and m1 * 4 == m4
    assert mem["f4", "f4"]["table"] == 2 * mem["f4", "f2"]["table"]


def test_table_memory_256_map(ctx):
    pat = mp.load_preset("camo", 64)           # its colour map is 256² (cells)
    assert pat.field_cmap.resolution == (256, 256)
    gp = gl_pattern.GPUPattern(pat, ctx, table_dtype="f2")
    ny, nx = pat.table.atlas.shape[:2]
    assert gp.table.size == (nx, ny)
    assert gp.nbytes["table"] == nx * ny * 4 * 2
    print(f"\ncolour table of a 256² map: atlas {nx}x{ny}, {gp.nbytes['table'] / 2**20:.2f} MiB as f16 RGBA")
    assert gp.nbytes["table"] <= 16 * 10 ** 6
    gp.release()
