// gpu-table.js — the pre-filtered colour table (micropatterns.core.colorfilter.ColorTable) built
// on the GPU from the folded colour map, on the σ ladder of the manifest's colour_table block.
//
// Each copy is the exact Gaussian blur of the clamped piecewise-linear map, separable: copy
// (i, j) = B_j C B_iᵀ. The blur weights depend only on the ladder and the map's resolution, so
// they are computed once, in float64 on the CPU (gpu-weights.js); the GPU does the two matrix
// products, which are what costs (a 256² map: ~10⁸ multiply-adds), and a colour edit reruns
// only those.

import { GLSL } from './gpu-sources.js';
import { tableWeights } from './gpu-weights.js';

// The passes (gpu-blur-y.frag, gpu-blur-x.frag, gpu-unpack.frag): the y blur of a 2D map, the
// x blur into three planes of four atlas columns, the planes into the atlas.
const { 'blur-y': BLUR_Y, 'blur-x': BLUR_X, unpack: UNPACK } = GLSL;

/** The table's programs: the y blur, the x blur, the planes into the atlas. */
export const TABLE_PASSES = [BLUR_Y, BLUR_X, UNPACK];

/**
 * A builder of one bake's colour table: the weights are made and uploaded once; build(texels)
 * runs the GPU passes for a map of the same resolution (a colour edit) into the same texture.
 * @param {object} px - passes(gl) (gpu-passes.js) or webgpuPasses(device, wgsl) (gpu-passes-webgpu.js).
 * @param {object} table - the manifest's colour_table block (ndim, atlas_size, axes).
 * @param {number[]} resolution - the folded map's texels per axis, x first (manifest colormap.resolution).
 * @param {object} [weights] - tableWeights(table, resolution) (gpu-weights.js), when made elsewhere.
 * @returns {{ texture, width, height, build(texels), dispose() }} texels: Float32Array of the map's
 *   linear RGB, (ry, rx, 3) row-major (1D: (rx, 3)); texture: RGBA32F (RGBA16F without filterable
 *   float32); dispose() deletes the builder's textures, the table's included.
 */
export function colourTableBuilder(px, table, resolution, weights = tableWeights(table, resolution)) {
  const { formats: gl } = px;   // WebGL2's format names (gpu-passes.js; WebGPU's: gpu-passes-webgpu.js)
  const rx = resolution[0], ry = table.ndim === 2 ? resolution[1] : 1;
  const [width, height] = table.atlas_size;
  const { x: gx, y: wy } = weights;
  if (gx.total !== width || (wy?.total ?? 1) !== height) {
    throw new Error(`colour table atlas ${width}x${height} does not match its axes' copies`);
  }
  const x = { weights: px.texture(gl.RGBA32F, rx, gx.groups, { data: gx.weights }),
              band: px.texture(gl.RG32F, 1, gx.groups, { data: gx.band }) };
  const y = wy && { weights: px.texture(gl.RGBA32F, Math.ceil(ry / 4), height, { data: wy.weights }),
                    band: px.texture(gl.RG32F, 1, height, { data: wy.band }) };
  // The map is only read (texelFetch): RGB32F takes the texels as they come, no RGBA copy.
  const map = px.texture(gl.RGB32F, rx, ry);
  const along = y && px.texture(gl.RGBA32F, rx, height);
  const planes = [0, 1, 2].map(() => px.texture(gl.RGBA32F, gx.groups, height));
  const texture = px.texture(px.linear32 ? gl.RGBA32F : gl.RGBA16F, width, height);

  function build(texels) {
    if (texels.length !== rx * ry * 3) throw new Error(`colour map has ${texels.length / 3} texels, not ${rx}x${ry}`);
    px.upload(map, gl.RGB32F, rx, ry, texels);
    let src = map;
    if (y) {   // 2D: the y blur of every y copy first (Python's order), then the x blur
      px.draw(BLUR_Y, [along], { w: rx, h: height, inputs: { src: map, ...y } });
      src = along;
    }
    px.draw(BLUR_X, planes, { w: gx.groups, h: height, inputs: { src, ...x } });
    const [red, green, blue] = planes;
    px.draw(UNPACK, [texture], { w: width, h: height, inputs: { red, green, blue } });
    return texture;
  }
  function dispose() {
    for (const t of [map, along, texture, ...planes, x.weights, x.band, y?.weights, y?.band]) if (t) px.remove(t);
  }
  return { texture, width, height, build, dispose };
}
