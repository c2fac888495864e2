// gpu-table.js — the pre-filtered colour table (micropatterns.core.colorfilter.ColorTable) built
// on the GPU from the folded colour map, on the σ ladder of the manifest's colour_table block.
//
// Each copy is the exact Gaussian blur of the clamped piecewise-linear map, separable: copy
// (i, j) = B_j C B_iᵀ. The blur weights depend only on the ladder and the map's resolution, so
// they are computed once, in float64 on the CPU (gpu-weights.js); the GPU does the two matrix
// products, which are what costs (a 256² map: ~10⁸ multiply-adds), and a colour edit reruns
// only those, and only where its change of the map reaches (px.rects).

import { GLSL } from './gpu-sources.js';
import { tableWeights } from './gpu-weights.js';

// The passes (gpu-blur-y.frag, gpu-blur-x.frag, gpu-unpack.frag): the y blur of a 2D map into
// three planes of four rows, the x blur into three planes of four atlas columns, each's planes
// into RGBA texels (the y copies, the atlas).
const { 'blur-y': BLUR_Y, 'blur-x': BLUR_X, unpack: UNPACK } = GLSL;

/** The table's programs: the y blur, the x blur, the planes into RGBA texels. */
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
  const { x: gx, y: gy } = weights;
  if (gx.total !== width || (gy?.total ?? 1) !== height) {
    throw new Error(`colour table atlas ${width}x${height} does not match its axes' copies`);
  }
  const x = { weights: px.texture(gl.RGBA32F, rx, gx.groups, { data: gx.weights }),
              band: px.texture(gl.RG32F, 1, gx.groups, { data: gx.band }) };
  // A square map's equal ladders share one weights object (tableWeights): one upload serves both.
  const y = gy && (gy === gx ? x : { weights: px.texture(gl.RGBA32F, ry, gy.groups, { data: gy.weights }),
                                     band: px.texture(gl.RG32F, 1, gy.groups, { data: gy.band }) });
  // The map is only read (texelFetch): RGB32F takes the texels as they come, no RGBA copy.
  const map = px.texture(gl.RGB32F, rx, ry);
  const along = y && px.texture(gl.RGBA32F, rx, height);
  const planesY = y && [0, 1, 2].map(() => px.texture(gl.RGBA32F, rx, gy.groups));
  const planes = [0, 1, 2].map(() => px.texture(gl.RGBA32F, gx.groups, height));
  const texture = px.texture(px.linear32 ? gl.RGBA32F : gl.RGBA16F, width, height);

  let built = null;   // the texels of the last build, where px.draw keeps what a rectangle leaves
  function build(texels) {
    if (texels.length !== rx * ry * 3) throw new Error(`colour map has ${texels.length / 3} texels, not ${rx}x${ry}`);
    const box = built && changedBox(built, texels, rx, ry);
    if (built && !box) return texture;   // the same map: the same table
    // A blur is linear, so the table changes only where a copy's rows read the changed
    // texels (their bands): rectangles of those rows by those columns (a brush stroke's dabs),
    // by whole groups of four (a fragment's outputs).
    const groupsY = y && box && reach(gy.band, box[2], box[3]);
    const groups = box && reach(gx.band, box[0], box[1]);
    const rows = groupsY ? groupsY.map(([g0, g1]) => [4 * g0, Math.min(4 * g1, height)]) : [[0, 1]];
    const cols = box && [[box[0], box[1] + 1]];
    const rects = (cols, rs, scale, end) => (box ? cols.flatMap(([c0, c1]) => rs.map(([r0, r1]) =>
      [c0 * scale, r0, Math.min(c1 * scale, end) - c0 * scale, r1 - r0])) : null);
    px.upload(map, gl.RGB32F, rx, ry, texels);
    let src = map;
    if (y) {   // 2D: the y blur of every y copy first (Python's order), then the x blur
      const [red, green, blue] = planesY;
      px.draw(BLUR_Y, planesY, { w: rx, h: gy.groups, inputs: { src: map, ...y }, rects: rects(cols, groupsY, 1, rx) });
      px.draw(UNPACK, [along], { w: rx, h: height, inputs: { red, green, blue }, ints: { rows: 1 },
                                 rects: rects(cols, rows, 1, rx) });
      src = along;
    }
    px.draw(BLUR_X, planes, { w: gx.groups, h: height, inputs: { src, ...x }, rects: rects(groups, rows, 1, gx.groups) });
    const [red, green, blue] = planes;
    px.draw(UNPACK, [texture], { w: width, h: height, inputs: { red, green, blue }, ints: { rows: 0 },
                                 rects: rects(groups, rows, 4, width) });
    if (px.rects) built = Float32Array.from(texels);
    return texture;
  }
  function dispose() {
    for (const t of new Set([map, along, texture, ...planes, ...(planesY || []), x.weights, x.band, y?.weights, y?.band])) if (t) px.remove(t);
  }
  return { texture, width, height, build, dispose };
}

// The texels' box that differs between two maps, [x0, x1, y0, y1] inclusive, or null where
// they are the same.
function changedBox(a, b, rx, ry) {
  let x0 = rx, x1 = -1, y0 = ry, y1 = -1;
  for (let j = 0; j < ry; j++) {
    for (let i = 0, at = 3 * j * rx; i < rx; i++, at += 3) {
      if (a[at] !== b[at] || a[at + 1] !== b[at + 1] || a[at + 2] !== b[at + 2]) {
        if (i < x0) x0 = i;
        if (i > x1) x1 = i;
        if (j < y0) y0 = j;
        y1 = j;
      }
    }
  }
  return x1 < 0 ? null : [x0, x1, y0, y1];
}

// The runs [start, end) of a pass's groups whose band (first, last: band[2r], band[2r + 1])
// meets the map's texels lo..hi.
function reach(band, lo, hi) {
  const runs = [];
  for (let r = 0; r < band.length / 2; r++) {
    if (band[2 * r + 1] < 0 || band[2 * r] > hi || band[2 * r + 1] < lo) continue;
    const last = runs[runs.length - 1];
    if (last && last[1] === r) last[1] = r + 1; else runs.push([r, r + 1]);
  }
  return runs;
}
